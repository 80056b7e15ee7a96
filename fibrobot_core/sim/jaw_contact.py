"""Where closing jaws meet what lies between them (the simulated rig's contact model, SPEC 8).

The jaws of a gripper face each other across its closing direction, centred at its tip; a fiber
lies between them where its centerline passes within their faces' reach (across the opening,
along the jaws' length, and within their height).  Closing, the jaws push a light fiber to the
middle and meet it at its extent across them: its width over the cosine of its angle from
perpendicular to the closing direction; several fibers side by side add up.  The fibers give a
little under the squeeze before the stick-slip drive stalls (``give``, a share of the extent):
a dry fiber's stiff wall little, a wet fiber, swollen, more (SPEC 8: "wet fibers a little less").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.sim.scene import FiberScene

DRY_GIVE = 0.03  # assumed: a dry fiber's wall (2-6 µm, 10-40 GPa) barely gives to the jaws
WET_GIVE = 0.10  # assumed: a wet fiber, swollen and flattened, gives about a tenth of its width


@dataclass(frozen=True)
class Jaws:
    """A gripper's jaws now: centred at ``tip_um`` (stage frame), closing along ``closing_deg``,
    ``opening_um`` apart, their bottom at ``tip_um[2]``, ``height_um`` tall, ``length_um`` long."""

    tip_um: tuple[float, float, float]
    closing_deg: float
    opening_um: float
    height_um: float
    length_um: float


def extent_between(scene: FiberScene, jaws: Jaws) -> float:
    """The fibers' total extent across the jaws (µm; 0: nothing between them)."""
    p = np.asarray(jaws.tip_um[:2], dtype=np.float64)
    a = np.radians(jaws.closing_deg)
    closing, along = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    bottom, top = jaws.tip_um[2], jaws.tip_um[2] + jaws.height_um
    total = 0.0
    for fiber in scene.fibers:
        line = fiber.centerline_um
        rel = line[:, :2] - p
        half = fiber.width_um / 2
        inside = ((np.abs(rel @ closing) <= jaws.opening_um / 2 + half) & (np.abs(rel @ along) <= jaws.length_um / 2)
                  & (line[:, 2] + half >= bottom) & (line[:, 2] - half <= top))
        if not inside.any():
            continue
        i = int(np.flatnonzero(inside)[np.argmin(np.abs(rel[inside] @ along))])
        j0, j1 = max(0, i - 3), min(len(line) - 1, i + 3)
        tangent = line[j1, :2] - line[j0, :2]
        cos_from_perpendicular = abs(float(tangent @ along)) / max(float(np.linalg.norm(tangent)), 1e-12)
        total += fiber.width_um / max(cos_from_perpendicular, 0.5)
    return total


def contact_opening_um(extent_um: float, give: float) -> float | None:
    """The opening where closing jaws stall on fibers of this extent (None: nothing to meet)."""
    return None if extent_um <= 0 else extent_um * (1.0 - give)
