"""The sample stage moving a scene: rotary stage about its axis, then XY.

Points of the sample (µm, in the sample's own frame) are rotated by the
rotary stage angle about the axis at ``axis_um`` and shifted by the XY
stage position, giving where they are under the camera.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fibrobot_core.sim.scene import FiberScene


def stage_transform(points_um: np.ndarray, *, angle_deg: float, xy_um: tuple[float, float] = (0.0, 0.0),
                    axis_um: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(N, 2 or 3) sample points -> their positions under the camera (z unchanged)."""
    a = np.radians(angle_deg)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    out = np.array(points_um, dtype=np.float64, copy=True)
    centre = np.asarray(axis_um, dtype=np.float64)
    out[:, :2] = (out[:, :2] - centre) @ rot.T + centre + np.asarray(xy_um, dtype=np.float64)
    return out


def inverse_stage_transform(points_um: np.ndarray, *, angle_deg: float, xy_um: tuple[float, float] = (0.0, 0.0),
                            axis_um: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Where points seen under the camera are in the sample's own frame."""
    shifted = np.array(points_um, dtype=np.float64, copy=True)
    shifted[:, :2] -= np.asarray(xy_um, dtype=np.float64)
    return stage_transform(shifted, angle_deg=-angle_deg, axis_um=axis_um)


def scene_on_stage(scene: FiberScene, *, angle_deg: float, xy_um: tuple[float, float] = (0.0, 0.0),
                   axis_um: tuple[float, float] = (0.0, 0.0)) -> FiberScene:
    """The scene as the stage presents it to the camera."""
    fibers = tuple(replace(f, centerline_um=stage_transform(f.centerline_um, angle_deg=angle_deg, xy_um=xy_um,
                                                              axis_um=axis_um)) for f in scene.fibers)
    def move(point_um):
        return tuple(float(v) for v in stage_transform(np.array([point_um], dtype=np.float64), angle_deg=angle_deg,
                                                        xy_um=xy_um, axis_um=axis_um)[0])

    bonds = tuple(replace(b, crossing_um=move(b.crossing_um)) for b in scene.bonds)
    debris = tuple(replace(d, centre_um=move(d.centre_um), heading_deg=d.heading_deg + angle_deg)
                   for d in scene.debris)
    return FiberScene(fibers=fibers, field_um=scene.field_um, bonds=bonds, debris=debris)
