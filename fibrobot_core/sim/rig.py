"""The simulated Fibrobot II put together: the rig (real drivers talking to
simulated controllers), a generated scene on the sample stage, the two tilted
cameras, the lights, and the grippers' jaw markers following the
manipulators.

Each manipulator has its own frame; where it sits in the stage frame
(``MOUNTS``: an origin and a turn about z, plus a small misalignment) is the
simulator's secret, which calibration has to find.  The designated marker
dot is at the manipulator's position; the jaw's tip is ``MARKER_TO_TIP_UM``
from it (SPEC 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.hardware.profile import load_profile
from fibrobot_core.hardware.rig import Rig
from fibrobot_core.sim.camera import SimCamera
from fibrobot_core.sim.markers import JawMarker, MarkerPattern
from fibrobot_core.sim.optics import fibrobot2_cameras
from fibrobot_core.sim.scene import FiberScene, random_fiber_scene

MARKER_TO_TIP_UM = (0.0, 400.0, -150.0)  # assumed: measured once per pattern on the real rig


@dataclass(frozen=True)
class Mount:
    """Where a manipulator's frame sits in the stage frame (µm, degrees)."""

    origin_um: tuple[float, float, float]
    heading_deg: float  # the manipulator's +y axis turned this much about z from the stage's +y

    def to_stage(self, p_um: np.ndarray) -> np.ndarray:
        a = np.radians(self.heading_deg)
        rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        return np.asarray(p_um, dtype=np.float64) @ rot.T + np.asarray(self.origin_um)


#: N reaches in from the north, S from the south, W from the west (SPEC 1),
#: their zero positions short of the field's centre; small misalignments.
MOUNTS = {
    "N": Mount(origin_um=(2050.0, 600.0, 300.0), heading_deg=0.4),
    "S": Mount(origin_um=(1950.0, 2800.0, 300.0), heading_deg=180.0 - 0.3),
    "W": Mount(origin_um=(700.0, 1700.0, 300.0), heading_deg=-90.0 + 0.2),
}


class SimulatedRig:
    def __init__(self, *, scene: FiberScene | None = None, clock=None, um_per_px: float = 2.24, seed: int = 0):
        self.rig = Rig.open(load_profile(), clock=clock)
        self.clock = self.rig.clock
        self.scene = scene or random_fiber_scene(seed, n_fibers=12, field_um=(4000.0, 3400.0),
                                                 length_um=(800.0, 2600.0), width_um=(20.0, 50.0),
                                                 max_lift_um=200.0)
        self.um_per_px = um_per_px
        self.field_centre_um = (self.scene.field_um[0] / 2, self.scene.field_um[1] / 2, 0.0)
        self.geometry = fibrobot2_cameras(um_per_px=um_per_px, look_at_um=self.field_centre_um, seed=seed)
        self.pattern = MarkerPattern()
        self.cameras = [
            SimCamera(f"camera {k + 1}", self.scene, clock=self.clock, um_per_px=um_per_px, geometry=g,
                      stage=self._stage_pose, axis_um=self.field_centre_um[:2], markers=self.markers,
                      calibration_light=lambda: self.rig.calibration_light.on,
                      backlight=lambda: self.rig.backlight.on, seed=seed + k)
            for k, g in enumerate(self.geometry)
        ]
        self.rig.backlight.set_intensity_percent(100.0)

    def _stage_pose(self) -> tuple[float, float, float]:
        """Where the sample stage is: read per frame, so only its three axes."""
        axes = self.rig.axes
        return tuple(axes[name].position() if name in axes else 0.0 for name in ("stage.x", "stage.y", "rotary"))

    def designated_dot_um(self, manipulator: str) -> np.ndarray:
        """Where the designated marker dot is now, in the stage frame (the truth)."""
        m = self.rig.manipulators[manipulator]
        return MOUNTS[manipulator].to_stage(np.array(m.position_um()))

    def markers(self) -> list[JawMarker]:
        out = []
        for name, mount in MOUNTS.items():
            if name not in self.rig.manipulators:
                continue
            dot = self.designated_dot_um(name)
            heading = mount.heading_deg
            # the pattern's origin (missing corner) is one pitch before the designated dot along its first row
            a = np.radians(heading)
            origin = dot - self.pattern.pitch_um * np.array([np.cos(a), np.sin(a), 0.0])
            out.append(JawMarker(origin_um=tuple(origin), heading_deg=heading, pattern=self.pattern))
        return out

    def close(self) -> None:
        self.rig.close()
