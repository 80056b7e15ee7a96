"""The manipulators' frames as the calibrations give them (SPEC 2).

Each manipulator's calibration holds one 3x4 matrix per camera, mapping its
own positions (the marker dot's) to pixels.  From them:

- ``transfer``: a point from one manipulator's frame to another's; with two
  or more cameras by reprojection and triangulation, with Fibrobot I's one
  top camera through the glass plane (the point keeps its height above the
  glass);
- ``command_for_tip``: the position to send a manipulator so that its jaw's
  tip is at a point of its own frame (less the marker-to-tip offset);
- ``glass_z_um``: the glass's height in each frame: measured by touch-down
  (:mod:`.touch_down`: the contact's z plus the marker-to-tip offset) when
  there is one; else guessed: the calibrated rotary axis passes through a
  debris particle lying on the glass (less half its thickness), else the rig
  profile's value (``glass_source`` says which; ``guessed`` names the frames
  whose glass is not measured);
- ``field_on_glass``: where the image's corners meet the glass.

A calibration whose radial distortion was applied gives each camera's
model with its matrix (``distortions``): a pixel seen in a frame is
undistorted before it meets a matrix (``ideal``), and a point projected to
be found or drawn in a frame is distorted after it (``seen``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.calibration.camera_matrix import project
from fibrobot_core.calibration.distortion import RadialModel, distort_points, undistort_points
from fibrobot_core.calibration.rotary_axis import RotaryAxis
from fibrobot_core.calibration.triangulation import backproject_to_plane, transfer_point
from fibrobot_core.errors import BadInputError


@dataclass(frozen=True)
class ManipulatorFrame:
    name: str
    matrices: tuple[np.ndarray, ...]  # one per camera, the calibration's camera order
    marker_to_tip_um: np.ndarray
    glass_z_um: float
    rotary_axis: RotaryAxis | None
    glass_source: str = ""  # "touch-down <date>", "debris particle" or "rig profile"
    distortions: tuple[RadialModel | None, ...] = ()  # per camera; empty or None: none applied

    def tip_um(self, position_um) -> np.ndarray:
        return np.asarray(position_um, dtype=np.float64) + self.marker_to_tip_um

    def distortion(self, camera: int) -> RadialModel | None:
        return self.distortions[camera] if camera < len(self.distortions) else None

    def ideal(self, camera: int, uv_px) -> np.ndarray:
        """Pixels seen in camera ``camera``'s frames -> the pixels its matrix is exact for."""
        return undistort_points(self.distortion(camera), uv_px)

    def seen(self, camera: int, uv_px) -> np.ndarray:
        """The matrix's pixels -> where camera ``camera``'s frames show them."""
        return distort_points(self.distortion(camera), uv_px)

    def project(self, camera: int, points_um) -> np.ndarray:
        """(N, 3) points of this frame -> where camera ``camera``'s frames show them."""
        return self.seen(camera, project(self.matrices[camera], np.atleast_2d(np.asarray(points_um, dtype=float))))


class RigFrames:
    def __init__(self, frames: dict[str, ManipulatorFrame], camera_names: list[str]):
        self.frames = frames
        self.camera_names = camera_names

    @classmethod
    def from_calibrations(cls, calibrations: dict, profile, touch_downs: dict | None = None) -> RigFrames:
        """``calibrations``: manipulator -> :class:`~fibrobot_core.calibration.store.StoredCalibration`;
        ``touch_downs``: manipulator -> :class:`~fibrobot_core.automation.touch_down.TouchDown` (the glass
        measured; the others' guessed)."""
        touch_downs = touch_downs or {}
        frames, names = {}, None
        for name, cal in calibrations.items():
            if names is None:
                names = cal.camera_names
            elif cal.camera_names != names:
                raise BadInputError(f"the calibrations of {next(iter(frames))} and {name} are of different cameras")
            tip = cal.marker_to_tip_um
            if tip is None:
                tip = profile.gripper.marker_to_tip_um
            if tip is None:
                raise BadInputError(f"the calibration of {name} has no marker-to-tip offset and the rig profile "
                                    "gives none ([gripper] marker_to_tip_um): measure it by calibrating again")
            axis_doc = cal.document.get("rotary_axis")
            axis = None if not axis_doc else RotaryAxis(
                centre_um=tuple(axis_doc["centre_um"]), direction=tuple(axis_doc["direction"]),
                radius_um=float(axis_doc.get("radius_um", 0.0)), rms_um=float(axis_doc.get("rms_um", 0.0)),
                angles_deg=tuple(axis_doc.get("angles_deg", ())),
                feature_height_um=float(axis_doc.get("feature_height_um", 0.0)))
            if name in touch_downs:
                glass = touch_downs[name].contact_z_um + float(tip[2])
                source = f"touch-down {touch_downs[name].measured_at}"
            elif axis is not None:
                glass, source = axis.glass_z_um, "debris particle"
            elif name in profile.glass_z_um:
                glass, source = float(profile.glass_z_um[name]), "rig profile"
            else:
                raise BadInputError(f"the glass's height in {name}'s frame is unknown: calibrate the rotary axis "
                                    "(two cameras) or set [sample] glass_z_um in the rig profile")
            frames[name] = ManipulatorFrame(name, tuple(np.asarray(P, dtype=np.float64) for P in cal.matrices),
                                            np.asarray(tip, dtype=np.float64), glass, axis, source,
                                            tuple(cal.distortions))
        return cls(frames, names or [])

    @property
    def guessed(self) -> list[str]:
        """The frames whose glass height is a guess (no touch-down): what to touch down."""
        return [n for n, f in self.frames.items() if not f.glass_source.startswith("touch-down")]

    def __getitem__(self, name: str) -> ManipulatorFrame:
        try:
            return self.frames[name]
        except KeyError:
            raise BadInputError(f"no calibration of manipulator {name}: calibrate it first") from None

    def __contains__(self, name: str) -> bool:
        return name in self.frames

    @property
    def stereo(self) -> bool:
        return len(self.camera_names) >= 2

    def transfer(self, points_um, src: str, dst: str) -> np.ndarray:
        """(N, 3) points of frame ``src`` in frame ``dst``."""
        pts = np.atleast_2d(np.asarray(points_um, dtype=np.float64))
        if src == dst:
            return pts.copy()
        a, b = self[src], self[dst]
        if self.stereo:
            return transfer_point(pts, list(a.matrices), list(b.matrices), list(a.distortions) or None,
                                  list(b.distortions) or None)
        uv = b.ideal(0, a.project(0, pts))
        return backproject_to_plane(b.matrices[0], uv, pts[:, 2] - a.glass_z_um + b.glass_z_um)

    def command_for_tip(self, gripper: str, tip_um) -> np.ndarray:
        """The manipulator position (its frame) that puts its tip at ``tip_um`` (its frame)."""
        return np.asarray(tip_um, dtype=np.float64) - self[gripper].marker_to_tip_um

    def field_on_glass(self, frame: str, image_shape: tuple[int, int], camera: int = 0) -> np.ndarray:
        """(4, 3) corners of camera ``camera``'s image on the glass, in ``frame``:
        top-left, top-right, bottom-right, bottom-left (north is the top row)."""
        h, w = image_shape
        uv = np.array([[0.0, 0.0], [w - 1.0, 0.0], [w - 1.0, h - 1.0], [0.0, h - 1.0]])
        f = self[frame]
        return backproject_to_plane(f.matrices[camera], f.ideal(camera, uv), f.glass_z_um)

    def backproject(self, frame: str, uv_px, height_above_glass_um, camera: int = 0) -> np.ndarray:
        """Image points of one camera to ``frame`` at a height above the glass."""
        f = self[frame]
        uv = f.ideal(camera, np.atleast_2d(np.asarray(uv_px, dtype=np.float64)))
        return backproject_to_plane(f.matrices[camera], uv, f.glass_z_um + np.asarray(height_above_glass_um))
