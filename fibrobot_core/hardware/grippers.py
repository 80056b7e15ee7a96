"""The microgrippers: closing on a fiber until the jaws hold it, and telling an empty close apart.

Two kinds, chosen by the rig profile (the gripper axes' ``kind``):

- :class:`ClosedLoopGripper`: an SG-1730-M on an SLC linear stage with a position sensor (Fibrobot
  II).  Its opening is a position.  A close drives the jaw towards the closed position -- or, when
  the fiber's width is known, no further than that width less the squeeze margin -- and watches it:
  a jaw that stops progressing (less than ``stall_um`` in ``stall_ms``) is blocked by what lies
  between the jaws.  The jaw is then sent a new absolute target where it stands, so that the
  stick-slip drive stops pushing, and holds it there for the profile's ``max_hold_ms``.  A close
  that reaches the closed position (within ``empty_um``), or the width limit without meeting
  anything, had nothing between the jaws: an *empty close*, reported, never a fault.
- :class:`VoltageGripper`: an SG-06-EX-type end effector without a sensor (Fibrobot I), driven
  by its opening voltage (``MGOA``, read back by ``GGO``); the opening in µm comes from the
  profile's calibration table (:class:`OpeningTable`).  It cannot feel a fiber: its close reports
  the opening commanded, and whether anything is held as unknown (None).

A close returns a :class:`Closing`; :func:`wait_grips` waits for several at once (the jaws of a
cycle close together) and returns each one's :class:`GripResult`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fibrobot_core.errors import CommTimeout, ControllerError, DeviceError, LimitError, ParameterError, ProtocolError
from fibrobot_core.hardware import mcs_protocol as proto
from fibrobot_core.hardware.axes import (
    ARRIVED,
    MISSED_POLLS,
    POLL_S,
    LinearAxis,
    MoveStatus,
    MoveStopped,
    MoveTimeout,
    SoftLimits,
)
from fibrobot_core.hardware.mcs import TRANSIENT_ERRORS
from fibrobot_core.params import param, validate

TIMEOUT_MARGIN_S = 2.0


def transient(exc: Exception) -> bool:
    """A failed status poll that may simply be asked again (the jaw moves on either way)."""
    if isinstance(exc, ControllerError):
        return exc.code in TRANSIENT_ERRORS
    return isinstance(exc, (CommTimeout, ProtocolError))


@dataclass(frozen=True)
class GripParams:
    """How a closed-loop gripper decides that its jaws hold something."""

    squeeze_um: float = param(
        10.0, unit="µm", min=0.0, max=200.0,
        doc="how far below the fiber's expected width the jaws may close: the measured width errs by a few "
            "µm (median 5 %, docs/benchmarks.md) and a wet fiber, swollen and flattened, is met a little below "
            "it (SPEC 8); 10 µm is half the thinnest fiber (20 µm), so the jaws never close on one to nothing",
    )
    stall_um: float = param(
        1.0, unit="µm", min=0.001, max=100.0,
        doc="a jaw that moves less than this over stall_ms is blocked (at the SG-1730-M's 500 µm/s it moves "
            "50 µm in 100 ms; the sensor resolves nm)",
    )
    stall_ms: float = param(
        100.0, unit="ms", min=20.0, max=5000.0,
        doc="the window over which a blocked jaw shows no progress (five status polls of 20 ms)",
    )
    empty_um: float = param(
        2.0, unit="µm", min=0.0, max=100.0,
        doc="a close that ends this near the closed position had nothing between the jaws (no fiber is "
            "thinner than 10 µm)",
    )


@dataclass(frozen=True)
class GripResult:
    """What a close ended in.  ``stopped``: "blocked" (the jaw stopped progressing: it met something),
    "width" (it reached the expected width less the squeeze margin without meeting anything),
    "closed" (it reached the closed position) or "open-loop" (a voltage gripper reached its voltage).
    ``held``: something between the jaws (None: the gripper cannot tell, having no sensor)."""

    gripper: str
    opening_um: float
    held: bool | None
    stopped: str
    expected_width_um: float | None = None

    @property
    def empty(self) -> bool:
        return self.held is False

    def describe(self) -> str:
        if self.held:
            return f"{self.gripper}: holds at {self.opening_um:.1f} µm (the jaw was blocked)"
        if self.held is None:
            return f"{self.gripper}: closed to {self.opening_um:.1f} µm (open loop: a hold cannot be felt)"
        if self.stopped == "width":
            return (f"{self.gripper}: nothing met down to {self.opening_um:.1f} µm (expected a "
                    f"{self.expected_width_um:.1f} µm fiber)")
        return f"{self.gripper}: closed to {self.opening_um:.1f} µm, nothing between the jaws"

    def to_dict(self) -> dict:
        return {"gripper": self.gripper, "opening_um": round(self.opening_um, 2), "held": self.held,
                "stopped": self.stopped, "expected_width_um": None if self.expected_width_um is None
                else round(self.expected_width_um, 2)}


def _opening_target(low: float, expected_width_um: float | None, squeeze_um: float) -> float:
    if expected_width_um is None:
        return low
    if not (isinstance(expected_width_um, (int, float)) and math.isfinite(expected_width_um)
            and expected_width_um > 0):
        raise LimitError(f"expected width must be a positive number of µm, got {expected_width_um!r}")
    return max(low, float(expected_width_um) - squeeze_um)


class Closing(ABC):
    """A close in progress: :meth:`poll` looks once (None while it goes on), :meth:`wait` until done.
    Each gripper kind has its own (:class:`ClosedLoopClosing`, :class:`VoltageClosing`)."""

    clock = None

    @abstractmethod
    def poll(self) -> GripResult | None:
        """Look once: the result when the close has ended, None while it goes on."""

    @abstractmethod
    def stop(self) -> None:
        """Stop the jaw where it is."""

    def wait(self, *, check: Callable[[], None] | None = None) -> GripResult:
        return wait_grips([self], check=check)[0]


def wait_grips(closings: Sequence[Closing], *, check: Callable[[], None] | None = None) -> list[GripResult]:
    """Wait for several closes at once (each looked at every 20 ms); ``check`` may raise to end the
    wait, every gripper still closing is then stopped."""
    results: list[GripResult | None] = [None] * len(closings)
    while True:
        try:
            if check is not None:
                check()
            for k, c in enumerate(closings):
                if results[k] is None:
                    results[k] = c.poll()
        except BaseException:
            for k, c in enumerate(closings):
                if results[k] is None:
                    c.stop()
            raise
        if all(r is not None for r in results):
            return results
        closings[0].clock.sleep(POLL_S)


class ClosedLoopGripper:
    """An SG-1730-M on its linear stage: the opening in µm (0 = closed)."""

    def __init__(self, name: str, axis: LinearAxis, *, params: GripParams = GripParams(), hold_ms: int = 60000):
        validate(params)
        self.name, self.axis, self.params, self.hold_ms = name, axis, params, int(hold_ms)
        self.clock = axis.clock

    @property
    def limits(self) -> SoftLimits:
        return self.axis.limits

    def opening_um(self) -> float:
        return self.axis.position_um()

    def open_to_um(self, opening_um: float) -> MoveStatus:
        if not (isinstance(opening_um, (int, float)) and math.isfinite(opening_um)):
            raise LimitError(f"gripper {self.name}: opening must be a number of µm, got {opening_um!r}")
        return self.axis.move_to_um(opening_um)

    def close(self, expected_width_um: float | None = None) -> ClosedLoopClosing:
        """Start closing: towards the closed position, or to ``expected_width_um`` less the squeeze
        margin; the jaw is watched by the :class:`ClosedLoopClosing` returned."""
        p = self.params
        if self.axis.speed * p.stall_ms / 1000.0 < 4 * p.stall_um:
            raise ParameterError(f"gripper {self.name}: at {self.axis.speed:g} µm/s a free jaw moves less than "
                                 f"4 x stall_um ({p.stall_um:g} µm) in stall_ms ({p.stall_ms:g} ms): it would look "
                                 "blocked; raise stall_ms or lower stall_um")
        try:
            target = _opening_target(self.limits.low, expected_width_um, p.squeeze_um)
        except LimitError as exc:
            raise LimitError(f"gripper {self.name}: {exc}") from None
        stops = self.axis.controller.stops(self.axis.channel)  # a later stop ends the close
        status = self.axis.move_to(target, current=self.opening_um(), hold_ms=self.hold_ms)
        return ClosedLoopClosing(self, target, stops, status.timeout_s,
                                 None if expected_width_um is None else float(expected_width_um))

    def stop(self) -> None:
        self.axis.stop()


class ClosedLoopClosing(Closing):
    def __init__(self, gripper: ClosedLoopGripper, target: float, stops: int, timeout_s: float,
                 expected: float | None):
        self.gripper, self.target, self.expected = gripper, target, expected
        self.clock = gripper.clock
        self._stops, self._timeout_s = stops, timeout_s
        self._t0 = self.clock.now()
        self._deadline = self._t0 + timeout_s
        self._missed = 0  # status polls that failed in a row
        self._seen: deque[tuple[float, float]] = deque()  # (time, opening) over the last stall window
        self.result: GripResult | None = None

    def stop(self) -> None:
        self.gripper.stop()

    def poll(self) -> GripResult | None:
        if self.result is not None:
            return self.result
        g, axis = self.gripper, self.gripper.axis
        try:  # each query asked again by the driver after a garbled or busy reply
            status, opening = axis.controller.status(axis.channel), axis.position()
            self._missed = 0
        except DeviceError as exc:
            self._missed += 1
            if not transient(exc) or self._missed >= MISSED_POLLS:
                raise
            return None  # unknown this time: looked at again at the next poll
        now = self.clock.now()
        if status in proto.MOVING_STATUS:
            return self._watch(now, opening)
        # the move ended: at its target, or stopped by someone
        if axis.controller.stops(axis.channel) != self._stops and abs(opening - self.target) > ARRIVED:
            raise MoveStopped(f"gripper {g.name}: the close was stopped at {opening:.1f} µm")
        if abs(opening - self.target) > ARRIVED:
            raise DeviceError(f"gripper {g.name}: the close ended at {opening:.1f} µm, short of its target "
                              f"{self.target:.1f} µm: check the positioner (end stop, limits)")
        width_stop = self.expected is not None and self.target > g.limits.low
        return self._done(opening, "width" if width_stop else "closed")

    def _watch(self, now: float, opening: float) -> GripResult | None:
        """A jaw still driving: blocked when it made no progress over the stall window."""
        g, axis = self.gripper, self.gripper.axis
        window = g.params.stall_ms / 1000.0
        self._seen.append((now, opening))
        while len(self._seen) > 1 and self._seen[1][0] <= now - window:
            self._seen.popleft()
        if now - self._seen[0][0] >= window - 1e-9 and now - self._t0 >= window:
            values = [o for _t, o in self._seen]
            if max(values) - min(values) < g.params.stall_um:
                return self._hold_where_blocked()
        if now >= self._deadline:
            axis.stop()
            raise MoveTimeout(f"gripper {g.name}: the close did not end in {self._timeout_s:.1f} s, neither "
                              "blocked nor at its target; the jaw was stopped")
        return None

    def _hold_where_blocked(self) -> GripResult:
        """A new absolute target where the jaw stands: the drive stops pushing and holds it there."""
        g = self.gripper
        at = g.opening_um()
        g.axis.move_to(at, current=at, hold_ms=g.hold_ms).wait(timeout_s=TIMEOUT_MARGIN_S)
        return self._done(g.opening_um(), "blocked")

    def _done(self, opening: float, stopped: str) -> GripResult:
        held = stopped == "blocked" and opening - self.gripper.limits.low > self.gripper.params.empty_um
        self.result = GripResult(self.gripper.name, opening, held, stopped, self.expected)
        return self.result


# -- the voltage gripper ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class OpeningTable:
    """A voltage gripper's calibration: ``opening_um`` (increasing) against the ``value`` sent for it
    (``MGOA``'s opening value, 1/100 V; strictly monotonic, either way), interpolated linearly."""

    opening_um: tuple[float, ...]
    value: tuple[int, ...]

    def __post_init__(self):
        problems = self.problems()
        if problems:
            raise ParameterError("gripper opening table: " + "; ".join(problems))

    def problems(self) -> list[str]:
        o, v = self.opening_um, self.value
        out = []
        if len(o) != len(v) or len(o) < 2:
            return [f"needs as many openings as values, at least 2 (got {len(o)} and {len(v)})"]
        if any(b <= a for a, b in zip(o, o[1:])):
            out.append("the openings must increase from each to the next")
        steps = np.diff(np.asarray(v, dtype=np.float64))
        if not (np.all(steps > 0) or np.all(steps < 0)):
            out.append("the values must be monotonic (all increasing or all decreasing): a value cannot mean "
                       "two openings")
        lo, hi = proto.GRIPPER_VALUE_RANGE
        if any(not lo <= x <= hi for x in v):
            out.append(f"the values must be within {lo} .. {hi} (1/100 V)")
        return out

    @property
    def range_um(self) -> tuple[float, float]:
        return (self.opening_um[0], self.opening_um[-1])

    def value_for(self, opening_um: float) -> int:
        lo, hi = self.range_um
        if not (math.isfinite(opening_um) and lo <= opening_um <= hi):
            raise LimitError(f"opening {opening_um:g} µm is outside the calibrated table {lo:g} .. {hi:g} µm")
        return round(float(np.interp(opening_um, self.opening_um, self.value)))

    def opening_for(self, value: float) -> float:
        """The opening a value gives (a value beyond the table: its nearer end's opening)."""
        o, v = np.asarray(self.opening_um), np.asarray(self.value, dtype=np.float64)
        if v[0] > v[-1]:
            o, v = o[::-1], v[::-1]
        return float(np.interp(value, v, o))

    def value_per_um(self) -> float:
        """The table's mean slope (1/100 V per µm), for a speed in µm/s."""
        return abs(self.value[-1] - self.value[0]) / (self.opening_um[-1] - self.opening_um[0])


class VoltageGripper:
    """An SG-06-EX-type gripper on an end-effector channel of an MCS (no sensor): its opening set by
    voltage through ``table``; ``speed_um_s`` the opening speed (sent as 1/100 V per s)."""

    def __init__(self, name: str, controller, channel: int, table: OpeningTable, *, clock,
                 speed_um_s: float = 500.0, limits: SoftLimits | None = None, params: GripParams = GripParams()):
        validate(params)
        self.name, self.controller, self.channel, self.table, self.clock = name, controller, channel, table, clock
        self.params = params
        self.limits = limits or SoftLimits(*table.range_um)
        lo, hi = proto.GRIPPER_SPEED_RANGE
        self.speed_value = int(min(hi, max(lo, round(speed_um_s * table.value_per_um()))))
        self.speed_um_s = float(speed_um_s)

    def opening_um(self) -> float:
        return self.table.opening_for(self.controller.gripper_opening(self.channel))

    def open_to_um(self, opening_um: float) -> VoltageMove:
        if not (isinstance(opening_um, (int, float)) and math.isfinite(opening_um)):
            raise LimitError(f"gripper {self.name}: opening must be a number of µm, got {opening_um!r}")
        self.limits.check(f"gripper {self.name}", float(opening_um), "µm")
        try:
            value = self.table.value_for(float(opening_um))
        except LimitError as exc:
            raise LimitError(f"gripper {self.name}: {exc}") from None
        start = self.controller.gripper_opening(self.channel)
        self.controller.move_gripper_opening(self.channel, value, self.speed_value)
        return VoltageMove(self, value, abs(value - start) / self.speed_value + TIMEOUT_MARGIN_S)

    def close(self, expected_width_um: float | None = None) -> VoltageClosing:
        """Close to the closed end of the table, or to ``expected_width_um`` less the squeeze margin."""
        try:
            target = _opening_target(self.limits.low, expected_width_um, self.params.squeeze_um)
        except LimitError as exc:
            raise LimitError(f"gripper {self.name}: {exc}") from None
        return VoltageClosing(self, self.open_to_um(target), target,
                              None if expected_width_um is None else float(expected_width_um))

    def stop(self) -> None:
        self.controller.stop(self.channel)


class VoltageMove:
    """A voltage ramp: done when ``GGO`` reads the value sent (``wait`` returns the opening, µm)."""

    def __init__(self, gripper: VoltageGripper, value: int, timeout_s: float):
        self.gripper, self.value, self.timeout_s = gripper, value, timeout_s
        self.clock = gripper.clock
        self._stops = gripper.controller.stops(gripper.channel)
        self._deadline = self.clock.now() + timeout_s
        self._missed = 0
        self.done = False

    def poll(self) -> bool:
        g = self.gripper
        try:
            now = g.controller.gripper_opening(g.channel)
            self._missed = 0
        except DeviceError as exc:
            self._missed += 1
            if not transient(exc) or self._missed >= MISSED_POLLS:
                raise
            return False
        if now == self.value:
            self.done = True
            return True
        if g.controller.stops(g.channel) != self._stops:
            raise MoveStopped(f"gripper {g.name}: the opening move was stopped at {g.table.opening_for(now):.1f} µm")
        if self.clock.now() >= self._deadline:
            g.stop()
            raise MoveTimeout(f"gripper {g.name}: the opening value {self.value} was not reached in "
                              f"{self.timeout_s:.1f} s (it reads {now}); the gripper was stopped")
        return False

    def wait(self, timeout_s: float | None = None, *, check: Callable[[], None] | None = None) -> float:
        if timeout_s is not None:
            self._deadline = self.clock.now() + timeout_s
        while not self.poll():
            if check is not None:
                try:
                    check()
                except BaseException:
                    self.gripper.stop()
                    raise
            self.clock.sleep(POLL_S)
        return self.gripper.opening_um()


class VoltageClosing(Closing):
    def __init__(self, gripper: VoltageGripper, move: VoltageMove, target: float, expected: float | None):
        self.gripper, self.move, self.target, self.expected = gripper, move, target, expected
        self.clock = gripper.clock

    def stop(self) -> None:
        self.gripper.stop()

    def poll(self) -> GripResult | None:
        if not self.move.poll():
            return None
        return GripResult(self.gripper.name, self.target, None, "open-loop", self.expected)


def rig_grippers(profile, axes: dict, controllers: dict, clock) -> dict:
    """The grippers N, S, W a rig profile has: closed-loop on their ``gripper.M`` axes, or driven by
    voltage on the end-effector channels the profile names (with its ``[gripper.voltage]`` table)."""
    spec = profile.gripper
    out: dict = {m: ClosedLoopGripper(m, axes[f"gripper.{m}"], hold_ms=spec.max_hold_ms)
                 for m in ("N", "S", "W") if f"gripper.{m}" in axes}
    if profile.end_effectors:
        table = OpeningTable(spec.voltage_opening_um, spec.voltage_value)
        for e in profile.end_effectors:
            m = e.name.split(".", 1)[1]
            out[m] = VoltageGripper(m, controllers[e.controller], e.channel, table, clock=clock, speed_um_s=e.speed,
                                    limits=SoftLimits(*e.limits))
    return out


def voltage_openings(grippers: dict) -> dict[str, float]:
    """``gripper.M`` -> the opening (µm) of each voltage gripper, read back (its channel is no axis)."""
    return {f"gripper.{m}": g.opening_um() for m, g in grippers.items() if isinstance(g, VoltageGripper)}
