"""Generated fiber scenes with ground truth.

A scene is a set of fibers in the stage frame (µm; z up from the glass), each
a sampled 3D centerline with a width and a brightness along it.  Rendering is a
separate step (:mod:`fibrobot_core.sim.render`) so the same scene can be seen
by a top camera now and by the simulated rig's tilted cameras later.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FiberModel:
    """One fiber: ``centerline_um`` (N, 3) x, y, z in µm, sampled about every
    ``sample_step_um``; ``brightness`` (N,) the 8-bit grey level the polarized
    backlight gives it at each sample; ``width_um`` its width."""

    centerline_um: np.ndarray
    width_um: float
    brightness: np.ndarray

    @property
    def length_um(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.centerline_um, axis=0), axis=1)))


@dataclass(frozen=True)
class FiberScene:
    fibers: tuple[FiberModel, ...]
    field_um: tuple[float, float]  # (x extent, y extent) of the area fibers were placed in


def curly_centerline(
    rng: np.random.Generator,
    length_um: float,
    *,
    step_um: float,
    curl_deg_per_mm: float,
) -> np.ndarray:
    """A smooth planar curve starting at the origin: (N, 2) in µm.

    The heading is the integral of a curvature made of a few random sines, so
    the fiber bends smoothly; ``curl_deg_per_mm`` is the RMS turning rate.
    """
    n = max(2, int(round(length_um / step_um)) + 1)
    s = np.linspace(0.0, length_um, n)
    curvature = np.zeros(n)
    for _ in range(3):
        wavelength = rng.uniform(0.4, 1.5) * length_um
        curvature += np.sin(2 * np.pi * s / wavelength + rng.uniform(0, 2 * np.pi))
    curvature *= np.deg2rad(curl_deg_per_mm) / 1000.0 / np.sqrt(1.5)
    heading = rng.uniform(0, 2 * np.pi) + np.concatenate([[0.0], np.cumsum(curvature[1:] * np.diff(s))])
    steps = np.stack([np.cos(heading[1:]), np.sin(heading[1:])], axis=1) * np.diff(s)[:, None]
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


def random_fiber_scene(
    seed: int,
    *,
    n_fibers: int = 20,
    field_um: tuple[float, float] = (5400.0, 4500.0),
    length_um: tuple[float, float] = (800.0, 2600.0),
    width_um: tuple[float, float] = (14.0, 45.0),
    curl_deg_per_mm: float = 70.0,
    brightness_low: tuple[float, float] = (40.0, 80.0),
    brightness_ratio: tuple[float, float] = (1.5, 3.0),
    margin_um: float = 60.0,
    min_gap_um: float | None = None,
    sample_step_um: float = 4.0,
    max_tries: int = 200,
    max_lift_um: float = 0.0,
) -> FiberScene:
    """Fibers placed at random in ``field_um`` (x from 0, y from 0).

    Brightness varies smoothly along each fiber between ``lo`` and
    ``lo * ratio`` (``lo`` drawn from ``brightness_low``, ratio from
    ``brightness_ratio``, capped at 220), so it varies up to 3x along and between
    fibers as SPEC 8 suggests.  With ``min_gap_um`` set, fibers keep at least
    that gap to each other (no crossings); otherwise they may cross.
    """
    rng = np.random.default_rng(seed)
    fibers: list[FiberModel] = []
    occupied: list[np.ndarray] = []
    fx, fy = field_um
    for _ in range(n_fibers):
        for _attempt in range(max_tries):
            length = rng.uniform(*length_um)
            width = rng.uniform(*width_um)
            xy = curly_centerline(rng, length, step_um=sample_step_um, curl_deg_per_mm=curl_deg_per_mm)
            lo_span = xy.min(axis=0) - width / 2 - margin_um
            hi_span = xy.max(axis=0) + width / 2 + margin_um
            room = np.array([fx, fy]) - (hi_span - lo_span)
            if np.any(room < 0):
                continue
            xy = xy - lo_span + rng.uniform(0, 1, 2) * room
            if min_gap_um is not None and occupied:
                if _too_close(xy, width, occupied, fibers, min_gap_um):
                    continue
            break
        else:
            raise RuntimeError(f"could not place fiber {len(fibers) + 1} in {max_tries} tries; lower n_fibers")
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
        lo = rng.uniform(*brightness_low)
        hi = min(220.0, lo * rng.uniform(*brightness_ratio))
        phase = rng.uniform(0, 2 * np.pi)
        cycles = rng.uniform(0.5, 1.5)
        brightness = lo + (hi - lo) * (0.5 + 0.5 * np.sin(2 * np.pi * cycles * s / s[-1] + phase))
        z = np.full(len(xy), width / 2)
        if max_lift_um > 0:
            hump = np.sin(np.pi * (s / s[-1]) * rng.uniform(0.5, 2.0) + rng.uniform(0, np.pi)) ** 2
            z = z + rng.uniform(0.3, 1.0) * max_lift_um * hump
        centerline = np.column_stack([xy, z])
        fibers.append(FiberModel(centerline_um=centerline, width_um=float(width), brightness=brightness))
        occupied.append(xy)
    return FiberScene(fibers=tuple(fibers), field_um=(float(fx), float(fy)))


def _too_close(
    xy: np.ndarray, width: float, occupied: list[np.ndarray], fibers: list[FiberModel], gap: float
) -> bool:
    from scipy.spatial import cKDTree

    tree = cKDTree(xy)
    for other_xy, other in zip(occupied, fibers):
        limit = gap + (width + other.width_um) / 2
        if tree.query(other_xy, k=1, distance_upper_bound=limit)[0].min() < limit:
            return True
    return False
