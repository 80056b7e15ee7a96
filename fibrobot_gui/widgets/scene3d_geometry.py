"""The 3D view's geometry, without VTK's widgets: the jaws' poses from the calibration and the live
positions, the display map from N's (left-handed, as the cameras see it) frame to VTK's world, and
polylines built from arrays (one call into VTK per line set, not per point)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.calibration.triangulation import backproject_to_plane


def polylines(lines: list[np.ndarray], radii_um: list[float] | None = None, *, points: np.ndarray | None = None,
              vertices: bool = False):
    """A vtkPolyData of these (N_i, 3) lines, built from arrays in a few calls (a call into VTK per
    point hands the GIL over each time: hundreds of milliseconds while a cycle computes).
    ``radii_um``: each line's radius as the points' scalars (a tube filter's varying radius);
    ``points``: the lines index into these instead (``vertices``: each point drawn as well)."""
    import vtk
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

    if points is None:
        points = np.vstack(lines) if lines else np.zeros((0, 3))
        starts = np.cumsum([0] + [len(ln) for ln in lines])[:-1]
    else:
        starts = np.zeros(len(lines), dtype=np.int64)
    poly = vtk.vtkPolyData()
    vp = vtk.vtkPoints()
    vp.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=float), deep=True))
    poly.SetPoints(vp)

    def cells(offsets, connectivity):
        arr = vtk.vtkCellArray()
        arr.SetData(numpy_to_vtkIdTypeArray(np.asarray(offsets, dtype=np.int64), deep=True),
                    numpy_to_vtkIdTypeArray(np.asarray(connectivity, dtype=np.int64), deep=True))
        return arr
    if lines:
        sizes = [len(ln) for ln in lines]
        poly.SetLines(cells(np.cumsum([0] + sizes),
                            np.concatenate([s + np.arange(n) for s, n in zip(starts, sizes)])))
    if vertices:
        poly.SetVerts(cells(np.arange(len(points) + 1), np.arange(len(points))))
    if radii_um is not None:
        radius = np.concatenate([np.full(len(ln), r, dtype=float) for ln, r in zip(lines, radii_um)])
        poly.GetPointData().SetScalars(numpy_to_vtk(radius, deep=True))
    return poly


@dataclass(frozen=True)
class JawPose:
    """A gripper as the calibration and its live position put it, in N's frame (µm)."""

    tip_um: np.ndarray  # (3,) the jaw tip: the grip point
    direction: np.ndarray  # (3,) unit, from the marker dot towards the tip: the jaw's approach direction
    opening_um: float


def jaw_poses(frames, positions: dict) -> dict[str, JawPose]:
    """Each calibrated gripper's jaw pose from the live axis positions (``"N.x"`` …, ``"gripper.N"``)."""
    out = {}
    for g in ("N", "S", "W"):
        if g not in frames or not all(f"{g}.{a}" in positions for a in "xyz"):
            continue
        own = np.array([positions[f"{g}.{a}"] for a in "xyz"], dtype=float)
        marker, tip = frames.transfer(np.vstack([own, frames[g].tip_um(own)]), g, "N")
        d = tip - marker
        n = np.linalg.norm(d)
        out[g] = JawPose(tip, d / n if n > 0 else np.array([1.0, 0.0, 0.0]),
                         float(positions.get(f"gripper.{g}", 0.0)))
    return out


def image_axes(P: np.ndarray, glass_z_um: float, image_shape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Camera ``P``'s image directions u and v on the glass and its ray towards the camera (unit, N's frame)."""
    h, w = image_shape
    c = np.array([[w / 2, h / 2], [w / 2 + 100.0, h / 2], [w / 2, h / 2 + 100.0]])
    on_glass = backproject_to_plane(P, c, glass_z_um)
    above = backproject_to_plane(P, c[:1], glass_z_um + 500.0)[0]
    unit = [(v / np.linalg.norm(v)) for v in (on_glass[1] - on_glass[0], on_glass[2] - on_glass[0],
                                              above - on_glass[0])]
    return unit[0], unit[1], unit[2]


def display_map(e_u: np.ndarray, e_v: np.ndarray) -> np.ndarray:
    """The signed permutation (3x3) taking N's frame to VTK's world so that, seen from +z, the image's
    u points right and v down (u -> +x, v -> -y), z staying up."""
    A = np.zeros((3, 3))
    i = int(np.argmax(np.abs(e_u[:2])))
    j = 1 - i
    A[0, i] = np.sign(e_u[i]) or 1.0
    A[1, j] = -(np.sign(e_v[j]) or 1.0)
    A[2, 2] = 1.0
    return A


def widened(bounds, fraction: float) -> tuple:
    """(xmin, xmax, ymin, ymax, zmin, zmax) grown by ``fraction`` of each extent on either side."""
    b = np.asarray(bounds, dtype=float).reshape(3, 2)
    pad = (b[:, 1] - b[:, 0])[:, None] * fraction * np.array([-1.0, 1.0])
    return tuple((b + pad).ravel())
