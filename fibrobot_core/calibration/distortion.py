"""Radial lens distortion as the calibration applies it (SPEC 5, the
thesis's equations 10 and 11): an image point seen at ``u_d`` lies where the
pinhole matrix P puts it, ``u``, moved along the radius from the centre of
distortion ``c``::

    u_d = c + (u - c) (1 + k1 r^2 + k2 r^4),   r = |u - c|  (pixels)

P is exact for the *ideal* points ``u``; every pixel the analysis finds in a
frame is a *seen* point ``u_d``.  So a pixel on its way to a ray is
undistorted first (:meth:`RadialModel.undistort`), and a 3D point projected
to be drawn on, or looked for in, a frame is distorted after P
(:meth:`RadialModel.distort`).  A calibration applies its model only when
it moves a point by more than :data:`APPLY_ABOVE_PX` somewhere in the view;
below that the matrices alone are used (``None`` stands for "no distortion"
everywhere, and the functions here accept it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.errors import BadInputError

#: a distortion is applied when it moves a point by more than this somewhere in the view (px)
APPLY_ABOVE_PX = 0.5


@dataclass(frozen=True)
class RadialModel:
    """k1 (px^-2), k2 (px^-4) about ``centre_px`` (u, v)."""

    k1: float
    k2: float
    centre_px: tuple[float, float]

    def _factor(self, r2: np.ndarray) -> np.ndarray:
        return 1.0 + self.k1 * r2 + self.k2 * r2 ** 2

    def distort(self, uv) -> np.ndarray:
        """Ideal points (N, 2) -> where the camera sees them."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        rel = uv - self.centre_px
        return self.centre_px + rel * self._factor(np.sum(rel ** 2, axis=1))[:, None]

    def undistort(self, uv, iterations: int = 8) -> np.ndarray:
        """Seen points (N, 2) -> the ideal points P is exact for (Newton on the radius)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        rel = uv - self.centre_px
        rd = np.hypot(rel[:, 0], rel[:, 1])
        r = rd.copy()
        for _ in range(iterations):
            f = r * self._factor(r ** 2) - rd
            df = 1.0 + 3.0 * self.k1 * r ** 2 + 5.0 * self.k2 * r ** 4
            r = r - f / df
        scale = np.divide(r, rd, out=np.ones_like(rd), where=rd > 0)
        return self.centre_px + rel * scale[:, None]

    def shifted(self, corner) -> RadialModel:
        """The model of a crop starting at pixel ``corner`` (u0, v0)."""
        return RadialModel(self.k1, self.k2, (self.centre_px[0] - float(corner[0]),
                                              self.centre_px[1] - float(corner[1])))

    def corner_radius_px(self, image_shape: tuple[int, int]) -> float:
        h, w = image_shape[:2]
        cu, cv = self.centre_px
        return float(max(np.hypot(u - cu, v - cv) for u in (0.0, w - 1.0) for v in (0.0, h - 1.0)))

    def max_shift_px(self, image_shape: tuple[int, int]) -> float:
        """The largest move of a point anywhere in an image of ``image_shape``."""
        r = np.linspace(0.0, self.corner_radius_px(image_shape), 512)
        return float(np.max(np.abs(r * (self.k1 * r ** 2 + self.k2 * r ** 4))))

    def check_monotonic(self, image_shape: tuple[int, int]) -> None:
        """A model that folds the view over (two radii seen at one) is refused, naming it."""
        r = np.linspace(0.0, self.corner_radius_px(image_shape), 512)
        if np.any(1.0 + 3.0 * self.k1 * r ** 2 + 5.0 * self.k2 * r ** 4 <= 0):
            raise BadInputError(f"radial distortion k1 = {self.k1:.3g}, k2 = {self.k2:.3g} folds the image over "
                                "before its corners: not a lens's distortion; calibrate again")

    def to_dict(self) -> dict:
        return {"k1": self.k1, "k2": self.k2, "centre_px": [self.centre_px[0], self.centre_px[1]]}

    @classmethod
    def from_dict(cls, d: dict, where: str = "distortion") -> RadialModel:
        try:
            k1, k2 = float(d["k1"]), float(d["k2"])
            cu, cv = (float(x) for x in d["centre_px"])
        except (KeyError, TypeError, ValueError) as exc:
            raise BadInputError(f"{where} needs k1, k2 and centre_px [u, v]: {exc}") from exc
        if not all(np.isfinite([k1, k2, cu, cv])):
            raise BadInputError(f"{where}: k1, k2 and centre_px must be finite numbers")
        return cls(k1, k2, (cu, cv))


def undistort_points(model: RadialModel | None, uv) -> np.ndarray:
    """Seen pixels -> ideal pixels (unchanged without a model)."""
    uv = np.asarray(uv, dtype=np.float64)
    return uv.copy() if model is None else model.undistort(uv).reshape(uv.shape)


def distort_points(model: RadialModel | None, uv) -> np.ndarray:
    """Ideal pixels -> seen pixels (unchanged without a model)."""
    uv = np.asarray(uv, dtype=np.float64)
    return uv.copy() if model is None else model.distort(uv).reshape(uv.shape)


def shifted(model: RadialModel | None, corner) -> RadialModel | None:
    return None if model is None else model.shifted(corner)
