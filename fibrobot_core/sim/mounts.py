"""Where the simulated manipulators sit: each one's frame in the stage frame
(``MOUNTS``: an origin and a turn about z, plus a small misalignment; the
simulator's secret, which calibration has to find), and where its jaw's tip
is from the designated marker dot (``MARKER_TO_TIP_UM``, SPEC 2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: from the designated dot to the jaw's tip, in the manipulator's frame: ahead
#: along its +y (beyond the pattern's last row) and below the jaw's top face
MARKER_TO_TIP_UM = (0.0, 900.0, -150.0)  # assumed: measured once per pattern on the real rig
JAW_MIDDLE_FROM_DOT_UM = (125.0, 375.0)  # the jaw's middle seen from above, from the designated dot (x, y)


@dataclass(frozen=True)
class Mount:
    """Where a manipulator's frame sits in the stage frame (µm, degrees)."""

    origin_um: tuple[float, float, float]
    heading_deg: float  # the manipulator's +y axis turned this much about z from the stage's +y

    def to_stage(self, p_um: np.ndarray) -> np.ndarray:
        a = np.radians(self.heading_deg)
        rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        return np.asarray(p_um, dtype=np.float64) @ rot.T + np.asarray(self.origin_um)

    def from_stage(self, p_um: np.ndarray) -> np.ndarray:
        a = np.radians(self.heading_deg)
        rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        return (np.asarray(p_um, dtype=np.float64) - np.asarray(self.origin_um)) @ rot


#: N reaches in from the north, S from the south, W from the west (SPEC 1),
#: their zero positions short of the field's centre; small misalignments.
MOUNTS = {
    "N": Mount(origin_um=(2050.0, 600.0, 300.0), heading_deg=0.4),
    "S": Mount(origin_um=(1950.0, 2800.0, 300.0), heading_deg=180.0 - 0.3),
    "W": Mount(origin_um=(700.0, 1700.0, 300.0), heading_deg=-90.0 + 0.2),
}
