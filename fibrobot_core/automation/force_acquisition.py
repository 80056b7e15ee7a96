"""A test's force and the positions of its moving axes, sampled together (issue 17).

Each sample reads the force sensor, then each moving axis, every query stamped on the rig's clock
at both ends (the host's timestamps: the sensor and the axes may sit on different controller
units, whose replies come over different lines).  Every force reading is so bracketed by position
readings before and after it, and the positions are interpolated at the force's midpoint: a
sample's *skew* (its alignment error in time) is then half its force query's duration, the window
within which the sensor took the value.  The samples are taken at ``rate_hz`` in the procedure's own
thread while its move runs (:meth:`CurveRecorder.during`, the move's poll check), so the UI and the
other workers are not held up and STOP ALL reaches the controllers between two queries.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.errors import FibrobotError
from fibrobot_core.hardware.axes import POLL_S


class EndOfTest(FibrobotError):
    """The test's own end (the force dropped past its share of the peak, the limit was reached):
    raised from the sampling check to end the move there."""


@dataclass
class CurveRecorder:
    """Samples of ``sensor`` and ``axes`` (name -> axis with ``position()`` in µm) at ``rate_hz``
    on ``clock``; ``stop_when(recorder)`` (optional) names why the test ends, or None to go on."""

    sensor: object
    axes: dict[str, object]
    clock: object
    rate_hz: float = 200.0
    stop_when: Callable[[CurveRecorder], str | None] | None = None
    t_s: list[float] = field(default_factory=list)
    force_uN: list[float] = field(default_factory=list)
    positions_um: dict[str, list[float]] = field(default_factory=dict)  # as read (after each force reading)
    position_t_s: dict[str, list[float]] = field(default_factory=dict)  # each reading's midpoint
    skew_s: list[float] = field(default_factory=list)
    ended: str | None = None  # why the test ended (stop_when's reason)

    def __post_init__(self):
        for name in self.axes:
            self.positions_um.setdefault(name, [])
            self.position_t_s.setdefault(name, [])
        self._next_s: float | None = None

    def _read_positions(self) -> None:
        for name, axis in self.axes.items():
            t0 = self.clock.now()
            self.positions_um[name].append(float(axis.position()))
            self.position_t_s[name].append((t0 + self.clock.now()) / 2)

    def sample(self) -> None:
        """One sample: the force, then each axis (the first sample reads the axes before the force too)."""
        if not self.t_s and not any(self.positions_um.values()):
            self._read_positions()
        f = self.sensor.read()
        self._read_positions()
        self.t_s.append(f.t_s)
        self.force_uN.append(float(f.force_uN))
        self.skew_s.append((f.t_received_s - f.t_sent_s) / 2)

    def position_now_um(self, name: str) -> float:
        return self.positions_um[name][-1]

    def sample_for(self, duration_s: float, check: Callable[[], None] | None = None) -> None:
        """Sample at the rate for ``duration_s`` of the rig's clock (a baseline before the move)."""
        end = self.clock.now() + duration_s
        while self.clock.now() < end:
            self._one(check)

    def during(self, check: Callable[[], None] | None = None) -> Callable[[], None]:
        """The check a move's wait calls at each of its polls: samples at the rate until the next poll
        is due, calling ``check`` (the cycle's checkpoint) at each sample; raises :class:`EndOfTest`
        when ``stop_when`` says the test is over (the wait then stops the axis)."""

        def poll_check() -> None:
            until = self.clock.now() + POLL_S
            while True:
                self._one(check)
                if self.ended is not None:
                    raise EndOfTest(self.ended)
                if self.clock.now() + 1.0 / self.rate_hz > until:
                    return
        return poll_check

    def _one(self, check) -> None:
        if check is not None:
            check()
        period = 1.0 / self.rate_hz
        now = self.clock.now()
        if self._next_s is None:
            self._next_s = now
        elif now < self._next_s:
            self.clock.sleep(self._next_s - now)
        start = self.clock.now()
        self.sample()
        end = self.clock.now()
        self._next_s += period  # a fixed schedule: a late sample does not delay the next ones
        if self._next_s < end - period:
            self._next_s = end  # a whole period behind: no burst to catch up
        if self._next_s <= start and end <= start:
            # the sample took no time (the virtual clock's reads) and came more than a period late (time
            # passed outside the sampling): a next one due now would share its instant, two samples of one
            # time; the schedule goes on a period after it
            self._next_s = start + period
        if self.stop_when is not None and self.ended is None:
            self.ended = self.stop_when(self)

    # -- what was sampled ------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        out = {"t_s": np.asarray(self.t_s), "force_uN": np.asarray(self.force_uN),
               "skew_s": np.asarray(self.skew_s)}
        t = out["t_s"]
        for name, values in self.positions_um.items():  # each axis at the force readings' instants
            out[f"{name}_um"] = np.interp(t, np.asarray(self.position_t_s[name]), np.asarray(values)) if len(t) \
                else np.asarray([])
        return out

    @property
    def achieved_rate_hz(self) -> float:
        if len(self.t_s) < 2 or self.t_s[-1] <= self.t_s[0]:
            return 0.0
        return (len(self.t_s) - 1) / (self.t_s[-1] - self.t_s[0])

    @property
    def max_skew_ms(self) -> float:
        return 1000.0 * max(self.skew_s, default=0.0)

    def peak_uN(self) -> float:
        return max(self.force_uN, default=0.0)


def drop_or_limit(drop_share: float, min_peak_uN: float, displacement_um: Callable[[CurveRecorder], float],
                  limit_um: float, max_uN: float = float("inf")) -> Callable[[CurveRecorder], str | None]:
    """The usual end of a pull: the force fell below ``drop_share`` of a peak of at least ``min_peak_uN``
    (something broke or let go), the displacement reached ``limit_um``, or the sensor's reading reached
    ``max_uN`` (short of its range: it is never overloaded)."""
    def stop_when(rec: CurveRecorder) -> str | None:
        peak = rec.peak_uN()
        if rec.force_uN[-1] >= max_uN:
            return (f"the sensor read {rec.force_uN[-1]:.0f} µN, near its range: the pull stopped there "
                    "(nothing broke within the sensor's range)")
        if peak >= min_peak_uN and rec.force_uN[-1] < drop_share * peak:
            return f"the force fell to {rec.force_uN[-1]:.0f} µN from its peak of {peak:.0f} µN"
        if displacement_um(rec) >= limit_um:
            return f"the displacement limit of {limit_um:g} µm was reached"
        return None
    return stop_when


def move_while_sampling(statuses, rec: CurveRecorder, check: Callable[[], None] | None = None) -> None:
    """Wait for a move's axes while ``rec`` samples at each poll (its rate paces them); the test's own end
    (:class:`EndOfTest`) ends the move there; any axis still moving when the wait ends is stopped."""
    try:
        poll_check = rec.during(check)
        for st in statuses:
            st.wait(st.timeout_s + 5.0, check=poll_check, poll_s=0.0)
    except EndOfTest:
        pass
    finally:
        for st in statuses:
            if not st.done:
                st.axis.stop()
