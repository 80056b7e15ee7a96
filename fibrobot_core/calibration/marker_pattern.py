"""The dot-grid pattern glued on each gripper jaw (SPEC 1 and 5), one
definition for the rig profile, the tracker and the simulator.

``rows`` x ``cols`` dark dots of ``dot_diameter_um`` at ``pitch_um``, the
corner dot at row 0, column 0 left out as the orientation mark
(``missing_corner``), or the thesis's full grid (``missing_corner`` false),
which only the jaw's known direction orients.  In the pattern's own frame x
runs along a row (over the columns) and y down the columns (over the rows);
seen from the camera, the y axis is the x axis turned 90 degrees towards
+v, and the jaw points along +y (beyond the last row).  The designated dot,
the calibration point, is (row 0, col 1): next to the missing corner along
the first row, and the same dot of a full grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MarkerPattern:
    rows: int = 3
    cols: int = 4
    pitch_um: float = 250.0
    dot_diameter_um: float = 75.0
    missing_corner: bool = True

    designated: tuple[int, int] = (0, 1)  # (row, col)

    def local_dots(self) -> dict[tuple[int, int], tuple[float, float]]:
        """(row, col) -> (x, y) in pitches (the missing corner left out)."""
        return {(r, c): (float(c), float(r)) for r in range(self.rows) for c in range(self.cols)
                if (r, c) != (0, 0) or not self.missing_corner}

    @property
    def dot_count(self) -> int:
        return self.rows * self.cols - (1 if self.missing_corner else 0)

    def dots_local_um(self) -> np.ndarray:
        """(n, 2) dot centres in µm in the pattern's frame, row by row."""
        return np.array(list(self.local_dots().values())) * self.pitch_um

    def designated_local_um(self) -> np.ndarray:
        r, c = self.designated
        return np.array([c * self.pitch_um, r * self.pitch_um])


DEFAULT_PATTERN = MarkerPattern()
