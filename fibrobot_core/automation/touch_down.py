"""Touch-down: a jaw's tip lowered slowly onto the glass to find the glass's height in its manipulator's frame.

The tip is brought over a spot of the glass in view (between the view's
middle and the manipulator's own side, where no other jaw goes), a little
above where the glass is expected, then its Z positioner is sent slowly
towards a target at most ``max_below_um`` below the expected glass.  The
contact is the stall: a closed-loop positioner pressed on the glass stays
there and keeps driving, so its position stops progressing while it still
reports moving.  The axis is then stopped, the position read (the contact),
and the tip backed off straight up.  Reaching the lowest target without a
stall means no glass within the travel allowed: refused, the tip raised.

Positions after referencing are absolute, so a contact height stays valid
across re-referencing; the glass's height in the frame is the contact's z
plus the calibration's marker-to-tip offset.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np

from fibrobot_core.automation.cycle_geometry import ready_positions
from fibrobot_core.automation.motion import MotionChecker, MotionParams, Phase, run_phase
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.params import param

POLL_S = 0.02


class TouchDownFailed(FibrobotError):
    """No contact found (or the contact could not be told): the tip is raised again."""


@dataclass(frozen=True)
class TouchDownParams:
    """The touch-down (a jaw lowered slowly onto the glass to measure its height): speed, where it starts
    and how far it may go, how a contact is told, and the back-off."""

    speed_um_s: float = param(10.0, unit="µm/s", min=0.5, max=100.0, doc="the tip's speed while it is lowered")
    start_above_um: float = param(60.0, unit="µm", min=10.0, max=1000.0,
                                  doc="the lowering starts this far above the expected glass")
    max_below_um: float = param(40.0, unit="µm", min=5.0, max=500.0,
                                doc="never lowered further than this below the expected glass")
    stall_window_s: float = param(0.3, unit="s", min=0.05, max=5.0,
                                  doc="contact: the position progressed less than stall_um over this time")
    stall_um: float = param(0.2, unit="µm", min=0.01, max=10.0, doc="see stall_window_s")
    back_off_um: float = param(100.0, unit="µm", min=10.0, max=2000.0, doc="raised this far after the contact")
    spot_towards_side: float = param(0.5, unit="", min=0.0, max=0.95,
                                     doc="the spot: this fraction of the way from the view's middle to the "
                                         "manipulator's own edge")


@dataclass(frozen=True)
class TouchDown:
    """One manipulator's contact with the glass: its position at the contact (its frame, µm), the glass
    expected before, and when it was measured (UTC, ISO 8601)."""

    manipulator: str
    contact_um: tuple[float, float, float]
    expected_contact_z_um: float
    measured_at: str

    @property
    def contact_z_um(self) -> float:
        return float(self.contact_um[2])

    def to_document(self) -> dict:
        return {"contact_um": [round(float(v), 3) for v in self.contact_um],
                "expected_contact_z_um": round(float(self.expected_contact_z_um), 3),
                "measured_at": self.measured_at}


def touch_down_spot(frames, name: str, image_shape, params: TouchDownParams) -> np.ndarray:
    """The tip's point on the glass (its frame) where ``name`` touches down."""
    side = {"N": (0, 1), "S": (3, 2), "W": (0, 3)}  # corner indices of the view's edge on that side
    corners = frames.field_on_glass(name, image_shape)
    centre = corners.mean(axis=0)
    if name not in side:
        return centre
    a, b = side[name]
    edge = (corners[a] + corners[b]) / 2
    return centre + params.spot_towards_side * (edge - centre)


def refuse_touch_down(rig, frames, names) -> str | None:
    """Why a touch-down cannot start (None: it can); nothing has moved."""
    if frames is None:
        return "the manipulators are not calibrated: calibrate them first (fibrobot calibrate), then touch down"
    for name in names:
        if name not in rig.manipulators:
            return f"no manipulator {name!r} on this rig; its manipulators: {', '.join(rig.manipulators)}"
        if name not in frames:
            return f"{name} is not calibrated: calibrate it first (fibrobot calibrate), then touch down"
        m = rig.manipulators[name]
        for axis in (m.x, m.y, m.z):
            if not axis.controller.is_referenced(axis.channel):
                return f"{axis.name} is not referenced: reference the axes first (fibrobot reference)"
    return None


def touch_down(rig, frames, name: str, image_shape, *, params: TouchDownParams | None = None,
               motion: MotionParams | None = None, checker: MotionChecker | None = None, check=None,
               say=None) -> TouchDown:
    """Lower ``name``'s tip onto the glass and back; the others stay where they are (out of the way).
    ``check()`` is called at every poll (the stop latch, the control): it raises to cancel, and the axis
    is stopped.  Returns the contact; raises TouchDownFailed when none was found within the travel."""
    p, mp = params or TouchDownParams(), motion or MotionParams()
    check = check or (lambda: None)
    say = say or (lambda sentence: None)
    why = refuse_touch_down(rig, frames, [name])
    if why is not None:
        raise BadInputError(f"touch-down refused: {why}")
    checker = checker or MotionChecker(rig, frames, mp)
    f, m = frames[name], rig.manipulators[name]
    expected = f.glass_z_um - f.marker_to_tip_um[2]  # the z position at which the tip is expected on the glass
    spot = touch_down_spot(frames, name, image_shape, p)
    over = frames.command_for_tip(name, spot)
    high = checker.glass_safe_position(name, over)
    start = over.copy()
    start[2] = expected + p.start_above_um
    lowest = expected - p.max_below_um
    m.z.limits.check(m.z.name, lowest, "µm")  # never a target outside the soft limits, checked before moving
    current = checker.glass_safe_position(name, np.array(m.position_um()))
    say(f"touch-down {name}: to the spot {tuple(round(float(v), 1) for v in spot[:2])} µm, "
        f"glass expected at z = {expected:.1f} µm")
    for phase in (Phase("up", {name: current}, mp.approach_speed_um_s),
                  Phase("over the spot", {name: high}, mp.approach_speed_um_s),
                  Phase("down to the start", {name: start}, mp.final_speed_um_s)):
        run_phase(rig, checker, phase, control=_Checkpoint(check))
    contact_z = _lower_until_stall(m.z, lowest, p, rig.clock, check)
    x, y, _z = m.position_um()
    back = min(contact_z + p.back_off_um, m.z.limits.high) if contact_z is not None else start[2]
    m.z.set_speed(mp.final_speed_um_s)
    m.z.move_to_um(back).wait(check=check)
    if contact_z is None:
        raise TouchDownFailed(f"touch-down {name}: no glass within {p.max_below_um:g} µm below where it was "
                              f"expected (z = {expected:.1f} µm; lowered to {lowest:.1f} µm): check that the "
                              "slide is on the holder and the calibration is of this rig; the tip is raised")
    say(f"touch-down {name}: glass met at z = {contact_z:.2f} µm ({contact_z - expected:+.2f} µm from the "
        f"expected); backed off to {back:.1f} µm")
    return TouchDown(name, (float(x), float(y), float(contact_z)), float(expected),
                     datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"))


def _lower_until_stall(z_axis, lowest: float, p: TouchDownParams, clock, check) -> float | None:
    """The Z axis sent slowly to ``lowest``; the position where it stalled (stopped there), or None when
    it reached ``lowest`` free."""
    z_axis.set_speed(p.speed_um_s)
    status = z_axis.move_to_um(lowest)
    history: list[tuple[float, float]] = []  # (time, position)
    limit_s = status.timeout_s + 2 * p.stall_window_s
    deadline = clock.now() + limit_s
    try:
        while True:
            check()
            now, z = clock.now(), z_axis.position_um()
            history.append((now, z))
            moving = z_axis.controller.status(z_axis.channel) in (4,)
            if not moving:
                if abs(z - lowest) <= 0.05:
                    return None  # the lowest target reached: nothing in the way
                raise TouchDownFailed(f"{z_axis.name}: stopped at {z:.2f} µm before any contact was seen "
                                      "(stopped by someone else?): touch down again")
            old = [h for h in history if h[0] <= now - p.stall_window_s]
            if old and abs(old[-1][1] - z) < p.stall_um:
                z_axis.stop()
                return z_axis.position_um()
            if now > deadline:
                raise TouchDownFailed(f"{z_axis.name}: neither a contact nor the lowest target within "
                                      f"{limit_s:.1f} s: the axis was stopped")
            clock.sleep(POLL_S)
    except BaseException:
        z_axis.stop()
        raise


class _Checkpoint:
    """``check`` as the control run_phase polls (its ``checkpoint``)."""

    def __init__(self, check):
        self.checkpoint = check


def back_to_ready(rig, frames, checker: MotionChecker, name: str, image_shape, motion: MotionParams,
                  check) -> None:
    """``name`` up to the safe height and to its ready position, outside the view."""
    ready = ready_positions(rig, frames, checker, image_shape, motion)
    if name not in ready:
        return
    current = np.array(rig.manipulators[name].position_um())
    run_phase(rig, checker, Phase("up", {name: checker.glass_safe_position(name, current)},
                                  motion.approach_speed_um_s), control=_Checkpoint(check))
    run_phase(rig, checker, Phase("to ready", {name: ready[name]}, motion.approach_speed_um_s),
              control=_Checkpoint(check))
