"""Device interfaces composed of axes and lines: gripper, XY stage, lights,
zoom and focus.  Units: µm, degrees, percent; every target is checked before
anything is sent."""

from __future__ import annotations

import math

from fibrobot_core.errors import CommTimeout, LimitError
from fibrobot_core.hardware.axes import LinearAxis, MoveStatus


class Gripper:
    """An SG-1730-M microgripper on its linear stage: the opening in µm
    (0 = closed, up to 1000 µm)."""

    def __init__(self, name: str, axis: LinearAxis):
        self.name, self.axis = name, axis

    def opening_um(self) -> float:
        return self.axis.position_um()

    def open_to_um(self, opening_um: float) -> MoveStatus:
        if not (isinstance(opening_um, (int, float)) and math.isfinite(opening_um)):
            raise LimitError(f"gripper {self.name}: opening must be a number of µm, got {opening_um!r}")
        return self.axis.move_to_um(opening_um)

    def close(self) -> MoveStatus:
        return self.open_to_um(self.axis.limits.low)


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


class Light:
    """An illumination source with an intensity in percent (the polarized
    backlight, or the calibration light that shows the gripper markers)."""

    def __init__(self, name: str):
        self.name = name
        self._percent = 0.0

    @property
    def intensity_percent(self) -> float:
        return self._percent

    @property
    def on(self) -> bool:
        return self._percent > 0

    def set_intensity_percent(self, percent: float) -> None:
        if not (isinstance(percent, (int, float)) and 0.0 <= percent <= 100.0):
            raise LimitError(f"{self.name}: intensity must be 0 .. 100 %, got {percent!r}")
        self._do_set(float(percent))
        self._percent = float(percent)

    def _do_set(self, percent: float) -> None:
        """A simulated light only remembers its setting; real drivers override this."""


class ZoomFocus:
    """The Navitar optics: zoom factor, µm per pixel, focus position (steps)."""

    def __init__(self, navitar):
        self.navitar = navitar

    def set_zoom(self, zoom: float) -> None:
        self.navitar.set_zoom(zoom)

    def zoom(self) -> float:
        return self.navitar.zoom()

    def um_per_px(self) -> float:
        return self.navitar.um_per_px()

    def focus_steps(self) -> int:
        return self.navitar.position(self.navitar.focus_motor)

    def focus_range_steps(self) -> int:
        """The focus motor's travel: 0 .. this many steps (the controller's own maximum)."""
        return self.navitar.max_steps(self.navitar.focus_motor)

    def move_focus(self, steps: int) -> None:
        self.navitar.move(self.navitar.focus_motor, int(steps))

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
