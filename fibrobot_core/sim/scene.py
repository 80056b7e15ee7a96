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
class BondModel:
    """Two fibers of the scene bonded where they cross: ``primary`` and
    ``secondary`` index ``FiberScene.fibers``; the secondary lies on top at
    ``crossing_um`` (x, y, z of the contact, the top of the primary);
    ``angle_deg`` (0..90) is the crossing angle in the glass plane."""

    primary: int
    secondary: int
    crossing_um: tuple[float, float, float]
    angle_deg: float


@dataclass(frozen=True)
class DebrisModel:
    """A particle on the glass: an ellipse of ``axes_um`` (full lengths) turned
    ``heading_deg``, centred at ``centre_um`` (x, y, z = its half height)."""

    centre_um: tuple[float, float, float]
    axes_um: tuple[float, float]
    heading_deg: float
    brightness: float


@dataclass(frozen=True)
class FiberScene:
    fibers: tuple[FiberModel, ...]
    field_um: tuple[float, float]  # (x extent, y extent) of the area fibers were placed in
    bonds: tuple[BondModel, ...] = ()
    debris: tuple[DebrisModel, ...] = ()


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
        s = arc_length(xy)
        brightness = brightness_along(rng, s, brightness_low, brightness_ratio)
        centerline = np.column_stack([xy, width / 2 + lift_along(rng, s, max_lift_um)])
        fibers.append(FiberModel(centerline_um=centerline, width_um=float(width), brightness=brightness))
        occupied.append(xy)
    return FiberScene(fibers=tuple(fibers), field_um=(float(fx), float(fy)))


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length (from 0) along (N, 2 or 3) points."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def brightness_along(rng: np.random.Generator, s: np.ndarray, low: tuple[float, float],
                     ratio: tuple[float, float]) -> np.ndarray:
    """A grey level varying smoothly along arc length ``s`` between ``lo`` and
    ``lo * ratio`` (capped at 220)."""
    lo = rng.uniform(*low)
    hi = min(220.0, lo * rng.uniform(*ratio))
    phase = rng.uniform(0, 2 * np.pi)
    cycles = rng.uniform(0.5, 1.5)
    return lo + (hi - lo) * (0.5 + 0.5 * np.sin(2 * np.pi * cycles * s / s[-1] + phase))


def lift_along(rng: np.random.Generator, s: np.ndarray, max_lift_um: float) -> np.ndarray:
    """How far a dry, curly fiber's centerline rises off its resting height
    along arc length ``s``: a smooth hump of up to ``max_lift_um``."""
    if max_lift_um <= 0:
        return np.zeros(len(s))
    hump = np.sin(np.pi * (s / s[-1]) * rng.uniform(0.5, 2.0) + rng.uniform(0, np.pi)) ** 2
    return rng.uniform(0.3, 1.0) * max_lift_um * hump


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
