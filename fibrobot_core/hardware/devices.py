"""Device interfaces composed of axes and lines: XY stage, zoom and focus
(the grippers are in :mod:`.grippers`, the lights in :mod:`.lights`).  Units:
µm, degrees, percent; every target is checked before anything is sent."""

from __future__ import annotations

from fibrobot_core.errors import CommTimeout
from fibrobot_core.hardware.axes import LinearAxis, MoveStatus
from fibrobot_core.hardware.lights import Light  # noqa: F401 (the lights' interface, long imported from here)


class XYStage:
    def __init__(self, x: LinearAxis, y: LinearAxis):
        self.x, self.y = x, y

    def position_um(self) -> tuple[float, float]:
        return (self.x.position_um(), self.y.position_um())

    def move_to_um(self, target_um: tuple[float, float]) -> list[MoveStatus]:
        tx, ty = (float(v) for v in target_um)
        self.x.limits.check(self.x.name, tx, "µm")  # both checked before either moves
        self.y.limits.check(self.y.name, ty, "µm")
        return [self.x.move_to_um(tx), self.y.move_to_um(ty)]


class ZoomFocus:
    """The Navitar optics: zoom factor, µm per pixel, focus position (steps)."""

    def __init__(self, navitar):
        self.navitar = navitar
        self.homed_motors: tuple[int, ...] = ()  # the motors homed when the rig opened
        self.motion = None  # the rig's MotionRecord: zoom and focus moves noted as the axes' are

    def _commanded(self) -> None:
        if self.motion is not None:
            self.motion.commanded()

    def set_zoom(self, zoom: float) -> None:
        self.navitar.set_zoom(zoom)
        self._commanded()

    def zoom(self) -> float:
        return self.navitar.zoom()

    def um_per_px(self) -> float:
        return self.navitar.um_per_px()

    def focus_steps(self) -> int:
        return self.navitar.position(self.navitar.focus_motor)

    def move_focus(self, steps: int) -> None:
        self.navitar.move(self.navitar.focus_motor, int(steps))
        self._commanded()

    def zoom_range(self) -> tuple[float, float]:
        table = self.navitar.table
        return (float(min(table.zoom)), float(max(table.zoom)))

    def wait_idle(self, clock, timeout_s: float = 10.0) -> None:
        """Until both motors stand (a zoom or focus move takes up to seconds)."""
        deadline = clock.now() + timeout_s
        motors = (self.navitar.zoom_motor, self.navitar.focus_motor)
        while not all(self.navitar.is_idle(m) for m in motors):
            if clock.now() > deadline:
                raise CommTimeout(f"the Navitar optics did not stop moving within {timeout_s:g} s: check the "
                                    "controller's power and cable, then try again")
            clock.sleep(0.02)
        if self.motion is not None:
            self.motion.ended()
