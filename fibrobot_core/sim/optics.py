"""Camera geometry of the simulated rig: pinhole cameras with 3x4 matrices.

Fibrobot II's two cameras face each other across the sample, east and west,
each image plane tilted 15 degrees from horizontal about the stage's Y axis
(SPEC 1 and 8), at about 86 mm working distance, so the optics are nearly
affine.  Small unknown misalignments make the true matrices differ from the
nominal ones, which gives calibration something to find.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WORKING_DISTANCE_UM = 86_000.0  # assumed (SPEC 8)


def rotation(rx_deg: float = 0.0, ry_deg: float = 0.0, rz_deg: float = 0.0) -> np.ndarray:
    """R = Rz Ry Rx (angles in degrees)."""
    x, y, z = np.radians([rx_deg, ry_deg, rz_deg])
    rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class PinholeCamera:
    """``P = K [R | t]`` maps stage-frame µm (x east, y south, z up) to pixels
    (u right, v down), then the lens's radial distortion moves each point
    along the radius from the principal point, by ``distortion_px`` at the
    image's farthest corner (a cubic in the radius; positive outwards,
    pincushion; negative inwards, barrel; 0: none)."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_shape: tuple[int, int]
    distortion_px: float = 0.0

    @property
    def P(self) -> np.ndarray:
        """The linear part only (what a calibration without distortion can find)."""
        return self.K @ np.hstack([self.R, self.t.reshape(3, 1)])

    def _distort(self, uv: np.ndarray) -> np.ndarray:
        if self.distortion_px == 0.0:
            return uv
        h, w = self.image_shape
        c = np.array([self.K[0, 2], self.K[1, 2]])
        corner = max(np.hypot(u - c[0], v - c[1]) for u in (0.0, w - 1.0) for v in (0.0, h - 1.0))
        rel = uv - c
        return c + rel * (1.0 + self.distortion_px / corner ** 3 * np.sum(rel ** 2, axis=1))[:, None]

    def project(self, points_um: np.ndarray) -> np.ndarray:
        pts = np.asarray(points_um, dtype=np.float64)
        if pts.shape[-1] == 2:
            pts = np.column_stack([pts, np.zeros(len(pts))])
        cam = pts @ self.R.T + self.t
        uvw = cam @ self.K.T
        return self._distort(uvw[:, :2] / uvw[:, 2:3])

    @property
    def centre_um(self) -> np.ndarray:
        return -self.R.T @ self.t

    def zoomed(self, factor: float) -> PinholeCamera:
        """The same camera with the focal length times ``factor`` (a zoom
        change: the principal point stays, the pixel footprint shrinks)."""
        K = self.K.copy()
        K[0, 0] *= factor
        K[1, 1] *= factor
        K[0, 1] *= factor
        return PinholeCamera(K=K, R=self.R, t=self.t, image_shape=self.image_shape, distortion_px=self.distortion_px)


@dataclass(frozen=True)
class FocusModel:
    """Depth of field and defocus blur of the Navitar optics (SPEC 8: about
    150 µm depth of field at 1X, shrinking with zoom; assumed numbers).

    The focus motor moves the focal plane ``um_per_step`` per step, the
    plane being at the glass (z = 0) at ``in_focus_steps``.  Outside half the
    depth of field the blur grows with the distance from focus, its radius
    set by the numerical aperture, which grows with zoom.
    """

    um_per_step: float = 0.05
    in_focus_steps: int = 20_000
    dof_at_1x_um: float = 150.0
    na_at_1x: float = 0.015

    def focal_plane_um(self, steps: float) -> float:
        return (steps - self.in_focus_steps) * self.um_per_step

    def steps_for_plane(self, z_um: float) -> int:
        return int(round(self.in_focus_steps + z_um / self.um_per_step))

    def depth_of_field_um(self, zoom: float) -> float:
        return self.dof_at_1x_um / zoom

    def blur_sigma_um(self, *, zoom: float, focus_steps: float, object_z_um: float) -> float:
        """Gaussian sigma (µm on the sample) added by defocus for an object at ``object_z_um``."""
        out_of_focus = abs(object_z_um - self.focal_plane_um(focus_steps)) - self.depth_of_field_um(zoom) / 2
        return 0.5 * self.na_at_1x * zoom * max(0.0, out_of_focus)


DEFAULT_FOCUS = FocusModel()


def looking_down(*, um_per_px: float, image_shape: tuple[int, int], look_at_um: tuple[float, float, float],
                 tilt_deg: float = 0.0, misalign_deg: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 distance_um: float = WORKING_DISTANCE_UM) -> PinholeCamera:
    """A camera above ``look_at_um`` tilted by ``tilt_deg`` about the Y axis
    (positive: it sits west and looks east), with ``um_per_px`` on the sample
    at the look-at point."""
    h, w = image_shape
    f = distance_um / um_per_px
    K = np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]])
    # looking straight down: camera x = stage x, camera y = stage y (image v down = south),
    # camera z (optical axis) = -stage z
    down = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    R = rotation(*misalign_deg) @ rotation(ry_deg=-tilt_deg) @ down
    target = np.asarray(look_at_um, dtype=np.float64)
    centre = target - distance_um * (R.T @ np.array([0.0, 0.0, 1.0]))
    t = -R @ centre
    return PinholeCamera(K=K, R=R, t=t, image_shape=image_shape)


def fibrobot2_cameras(*, um_per_px: float, image_shape: tuple[int, int] = (2056, 2452),
                      look_at_um: tuple[float, float, float] = (0.0, 0.0, 0.0), seed: int | None = 0,
                      misalign_deg: float = 1.0) -> tuple[PinholeCamera, PinholeCamera]:
    """The two tilted views: camera 1 west (+15 deg), camera 2 east (-15 deg),
    each with a small random misalignment (``seed`` None: none)."""
    rng = np.random.default_rng(seed)

    def jitter():
        return (0.0, 0.0, 0.0) if seed is None else tuple(rng.normal(0.0, misalign_deg, 3))

    return (looking_down(um_per_px=um_per_px, image_shape=image_shape, look_at_um=look_at_um, tilt_deg=15.0,
                         misalign_deg=jitter()),
            looking_down(um_per_px=um_per_px, image_shape=image_shape, look_at_um=look_at_um, tilt_deg=-15.0,
                         misalign_deg=jitter()))
