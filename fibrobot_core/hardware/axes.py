"""Positioner axes in µm and degrees, over an MCS channel.

Every public method validates before anything reaches the controller: a
target outside the soft limits raises :class:`LimitError`, an absolute move
of an unreferenced positioner :class:`NotReferenced`.  Moves return a
:class:`MoveStatus` (ophyd style) with ``wait(timeout)``, ``cancel()`` and
callbacks.  Jogs are absolute moves to the checked target, never relative
moves, so a lost reply cannot move a stage twice and the limit check holds.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

from fibrobot_core.errors import CommTimeout, ControllerError, DeviceError, LimitError, NotReferenced, ProtocolError
from fibrobot_core.hardware.mcs import TRANSIENT_ERRORS, McsController

NM_PER_UM = 1000.0
UDEG_PER_DEG = 1_000_000.0
POLL_S = 0.02
ARRIVED = 0.01  # µm or degrees: a stopped axis this close to its target had arrived
MISSED_POLLS = 10  # a move's status polls that may fail in a row (each already retried) before the wait gives up


class MoveTimeout(CommTimeout):
    """A move did not finish in the time its distance and speed allow; the axis was stopped."""


class MoveStopped(DeviceError):
    """A move ended because the axis was stopped (STOP ALL, a fault's safe state), not at its target:
    a stopped move is not a finished one."""


def _missed_poll(exc: Exception) -> bool:
    """A status poll that failed but may simply be asked again (the move goes on either way)."""
    if isinstance(exc, ControllerError):
        return exc.code in TRANSIENT_ERRORS
    return isinstance(exc, (CommTimeout, ProtocolError))


@dataclass(frozen=True)
class SoftLimits:
    low: float
    high: float

    def check(self, name: str, target: float, unit: str) -> None:
        if not math.isfinite(target):
            raise LimitError(f"{name}: target {target!r} {unit} is not a finite number")
        if not self.low <= target <= self.high:
            raise LimitError(
                f"{name}: target {target:g} {unit} is outside the soft limits {self.low:g} .. {self.high:g} {unit}"
            )


class MoveStatus:
    """The progress of one move.  ``wait`` polls the channel until it stops
    moving, within ``timeout_s`` (default: the distance at the axis speed
    plus a margin); on timeout the axis is stopped and MoveTimeout raised."""

    def __init__(self, axis: _McsAxis, target: float, timeout_s: float):
        self.axis = axis
        self.target = target
        self.timeout_s = timeout_s
        self.done = False
        self.cancelled = False
        self._stops = axis.controller.stops(axis.channel)  # the channel's stops so far: a later one ends the move
        self._callbacks: list[Callable[[MoveStatus], None]] = []
        self._lock = threading.Lock()

    def add_callback(self, fn: Callable[[MoveStatus], None]) -> None:
        with self._lock:
            if not self.done:
                self._callbacks.append(fn)
                return
        fn(self)

    def cancel(self) -> None:
        self.cancelled = True
        self.axis.stop()
        self._finish()

    def wait(self, timeout_s: float | None = None, *, check: Callable[[], None] | None = None,
             poll_s: float = POLL_S) -> float:
        """Block until the move ends; returns the final position (µm or degrees).
        ``check`` is called at every poll and may raise to end the wait (cancel):
        the axis is then stopped.  A move that ended because the axis was stopped
        meanwhile (by anyone) raises :class:`MoveStopped`.  A failed status poll is
        asked again at the next poll, up to ``MISSED_POLLS`` in a row.  ``poll_s``: the sleep between polls
        (0: none, when ``check`` itself takes the time, as a test's sampling does)."""
        clock = self.axis.clock
        limit = self.timeout_s if timeout_s is None else timeout_s
        deadline = clock.now() + limit
        missed = 0
        while not self.done:
            if check is not None:
                try:
                    check()
                except BaseException:
                    self.axis.stop()
                    self._finish()
                    raise
            try:
                status = self.axis.controller.status(self.axis.channel)
                missed = 0
            except DeviceError as exc:
                missed += 1
                if not _missed_poll(exc) or missed >= MISSED_POLLS:
                    raise
                status = 4  # unknown this time: still moving as far as we know
            if status not in (1, 2, 4, 5, 6, 7):
                self._finish()
                if self.axis.controller.stops(self.axis.channel) != self._stops and not self.cancelled:
                    at = self.axis.position()
                    if abs(at - self.target) <= ARRIVED:
                        break  # it had arrived when the stop came
                    raise MoveStopped(f"{self.axis.name}: the move to {self.target:g} {self.axis.unit} was stopped "
                                      f"at {at:g} {self.axis.unit}")
                break
            if clock.now() >= deadline:
                self.axis.stop()
                self._finish()
                raise MoveTimeout(f"{self.axis.name}: move to {self.target:g} did not finish in {limit:.1f} s; "
                                  "the axis was stopped")
            if poll_s > 0:
                clock.sleep(poll_s)
        return self.axis.position()

    def _finish(self) -> None:
        with self._lock:
            if self.done:
                return
            self.done = True
            callbacks, self._callbacks = self._callbacks, []
        if self.axis.motion is not None:
            self.axis.motion.ended()
        for fn in callbacks:
            fn(self)


class _McsAxis:
    unit = ""
    scale = 1.0  # controller units per public unit

    def __init__(self, name: str, controller: McsController, channel: int, limits: SoftLimits, *,
                 clock, direction: int = 1, speed: float = 1000.0, timeout_margin_s: float = 2.0, motion=None):
        if direction not in (1, -1):
            raise ValueError(f"{name}: direction must be +1 or -1, got {direction!r}")
        self.name, self.controller, self.channel, self.limits = name, controller, channel, limits
        self.clock, self.direction, self.speed, self.margin = clock, direction, speed, timeout_margin_s
        self.motion = motion  # the rig's MotionRecord: each move noted when sent and when seen to end

    def position(self) -> float:
        return self.direction * self.controller.position(self.channel) / self.scale

    def stop(self) -> None:
        self.controller.stop(self.channel)

    def apply_speed(self) -> None:
        """Send the axis's closed-loop speed to the controller (it forgets it
        at power-up); the move timeouts assume this speed."""
        self.controller.set_speed(self.channel, self.speed * self.scale)  # refused there if it would be sent as 0

    def set_speed(self, speed: float) -> None:
        """Change the closed-loop speed (µm/s or deg/s) for the moves that follow."""
        if not math.isfinite(speed) or speed <= 0:
            raise LimitError(f"{self.name}: speed must be a positive number, got {speed!r}")
        try:
            self.controller.set_speed(self.channel, speed * self.scale)
        except LimitError as exc:
            raise LimitError(f"{self.name}: {exc}") from None
        self.speed = float(speed)  # once the controller has it

    def move_to(self, target: float, *, current: float | None = None, hold_ms: int = 60000) -> MoveStatus:
        """``current``: the position just read, if the caller has it (saves a query); ``hold_ms``: how
        long the controller holds the target once there (60000: until the next command)."""
        self.limits.check(self.name, target, self.unit)
        if not self.controller.is_referenced(self.channel):
            raise NotReferenced(f"{self.name}: position unknown (power cycled?): find the reference mark first")
        distance = abs(target - (self.position() if current is None else current))
        self.controller.move_absolute(self.channel, round(self.direction * target * self.scale), hold_ms)
        if self.motion is not None:
            self.motion.commanded()
        return MoveStatus(self, target, distance / self.speed + self.margin)

    def move_by(self, delta: float) -> MoveStatus:
        """A jog: an absolute move to the current position + delta, limit-checked."""
        if not math.isfinite(delta):
            raise LimitError(f"{self.name}: step {delta!r} {self.unit} is not a finite number")
        current = self.position()
        return self.move_to(current + delta, current=current)


class LinearAxis(_McsAxis):
    """A linear positioner in µm (nm inside the driver); ``speed`` in µm/s."""

    unit = "µm"
    scale = NM_PER_UM

    def move_to_um(self, target_um: float) -> MoveStatus:
        return self.move_to(target_um)

    def move_by_um(self, delta_um: float) -> MoveStatus:
        return self.move_by(delta_um)

    def position_um(self) -> float:
        return self.position()


class RotaryAxis(_McsAxis):
    """A rotary positioner in degrees (micro-degrees inside the driver); ``speed`` in deg/s."""

    unit = "deg"
    scale = UDEG_PER_DEG

    def move_to_deg(self, target_deg: float) -> MoveStatus:
        return self.move_to(target_deg)

    def angle_deg(self) -> float:
        return self.position()
