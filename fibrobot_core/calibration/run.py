"""The calibration run (SPEC 5): the manipulator is the calibration rig.

For one manipulator: park the others out of view, switch to the
calibration light, move the jaw through a 3D grid in the field and depth
of view, settle, capture every camera, track the marker, keep the sensor
position with the image points; solve each camera's matrix robustly;
validate on a separate cuboid (6 x 6 x 4 = 144 points by default) by
triangulating the tracked marker against the position sensors; measure the
marker-to-tip offset; calibrate the rotary stage's axis by following a
feature on the sample at several stage angles.

The run is cancellable (``cancel``, a ``threading.Event``) and reports
progress per point (``progress(phase, done, total)``).  Observations are
kept on the run object: when a camera fails mid-run the error says how
many were collected, ``resume()`` carries on from there, and ``solve()``
works with what there is.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from fibrobot_core.calibration.camera_matrix import MIN_POINTS, dlt, project
from fibrobot_core.calibration.distortion import RadialModel, distort_points, undistort_points
from fibrobot_core.calibration.jaw_tip import find_jaw_tip
from fibrobot_core.calibration.marker_tracker import track_marker
from fibrobot_core.calibration.robust import RadialDistortion, RobustSolve, estimate_radial_distortion, robust_dlt
from fibrobot_core.calibration.rotary_axis import RotaryAxis, blob_minor_axis_px, bright_blobs, fit_circle_3d, follow
from fibrobot_core.calibration.triangulation import backproject_to_plane, triangulate
from fibrobot_core.errors import BadInputError, DeviceError, FibrobotError


class CalibrationCancelled(FibrobotError):
    """The operator cancelled; the observations so far are kept on the run."""


class CalibrationInterrupted(FibrobotError):
    """A device failed mid-run; the observations so far are kept on the run."""


@dataclass(frozen=True)
class CalibrationSettings:
    grid: tuple[int, int, int] = (5, 5, 4)  # calibration points along x, y, z of the manipulator
    validation: tuple[int, int, int] = (6, 6, 4)  # the separate cuboid: 144 points
    span_fraction: float = 0.6  # of the free field of view (the view less the jaw's extent)
    jaw_extent_um: float = 1100.0  # the jaw with its pattern and tip, as seen from above (assumed)
    depth_um: float | None = None  # default: 300 µm / zoom within 40 .. 300 (twice the assumed depth of field)
    settle_s: float = 0.2  # after each move, before the frames are taken
    min_confidence: float = 0.5
    threshold_px: float = 1.0  # robust solve: errors below this are never rejected; validation: frames agree
    max_frames: int = 5  # validation: frames per point at most
    park_um: tuple[float, float, float] = (0.0, -9000.0, 1000.0)  # other manipulators, in their own frames
    rotary_angles_deg: tuple[float, ...] = tuple(float(a) for a in range(-30, 31, 5))
    # the sweep across the view at the volume's middle depth, for the radial distortion (the volume
    # alone stays near the image centre, where a lens's distortion is too small to measure); (0, 0): none
    distortion_grid: tuple[int, int] = (5, 5)
    distortion_span_fraction: float = 0.9  # of the free field of view along each image axis
    distortion_max_span_um: float = 6000.0  # at low zoom, no farther than 3 mm from the centre (assumed safe travel)


@dataclass
class Observation:
    commanded_um: tuple[float, float, float]
    measured_um: tuple[float, float, float]  # the position sensors
    image_px: list[tuple[float, float] | None]  # per camera; None where the marker was not found
    confidence: list[float]
    jaw_heading_deg: list[float | None] = field(default_factory=list)  # per camera: where the found jaw points


@dataclass
class CameraCalibration:
    name: str
    P: np.ndarray
    solve: RobustSolve
    distortion: RadialDistortion | None
    residuals_px: list[float | None]  # per calibration observation (None: not seen or rejected)
    model: str = ""  # the camera's identity, as it reports it (stored with the matrix)
    serial: str = ""
    jaw_heading_deg: float | None = None  # where the jaw pointed in this camera's frames (the markers' mean)

    @property
    def applied_distortion(self) -> RadialModel | None:
        """The distortion P goes with (its image points are undistorted by it), or None."""
        return self.distortion.model if self.distortion is not None and self.distortion.applied else None


@dataclass
class Validation:
    errors_um: list[float]  # per validation point that every camera saw
    mean_um: float
    max_um: float
    points: int
    missed: int  # validation points where a camera lost the marker
    method: str  # "triangulation" (two or more cameras) or "plane" (one camera, known height)


@dataclass
class ManipulatorCalibration:
    manipulator: str
    zoom: float | None
    um_per_px: float | None
    focus_steps: int | None
    cameras: list[CameraCalibration]
    observations: list[Observation]
    validation: Validation | None
    marker_to_tip_um: tuple[float, float, float] | None
    rotary_axis: RotaryAxis | None
    notes: list[str] = field(default_factory=list)
    partial: bool = False
    wall_s: float = 0.0
    simulated_s: float = 0.0


def grid_points(centre_um, span_um: tuple[float, float, float], shape: tuple[int, int, int],
                *, inset: float = 0.0) -> np.ndarray:
    """A box grid (serpentine order, so successive moves are short) of
    ``shape`` points over ``span_um`` about ``centre_um``; ``inset`` (0..1)
    shrinks the box by that share of a cell on each side."""
    axes = []
    for n, s in zip(shape, span_um):
        if n == 1:
            axes.append(np.zeros(1))
            continue
        half = s / 2 * (1 - inset / (n - 1) * 2) if inset else s / 2
        axes.append(np.linspace(-half, half, n))
    pts = []
    for k, z in enumerate(axes[2]):
        ys = axes[1] if k % 2 == 0 else axes[1][::-1]
        for j, y in enumerate(ys):
            xs = axes[0] if (j + k * len(ys)) % 2 == 0 else axes[0][::-1]
            pts.extend((x, y, z) for x in xs)
    return np.asarray(pts) + np.asarray(centre_um, dtype=np.float64)


class CalibrationRun:
    def __init__(self, bench, manipulator: str, settings: CalibrationSettings = CalibrationSettings(), *,
                 centre_um: tuple[float, float, float] | None = None,
                 progress: Callable[[str, int, int], None] | None = None, cancel: threading.Event | None = None):
        rig = bench.rig
        if manipulator not in rig.manipulators:
            raise BadInputError(f"no manipulator {manipulator!r} on this rig (it has {', '.join(rig.manipulators)})")
        if not bench.cameras:
            raise BadInputError("calibration needs at least one camera")
        self.bench, self.rig, self.name, self.settings = bench, rig, manipulator, settings
        self.manipulator = rig.manipulators[manipulator]
        self.progress = progress or (lambda phase, done, total: None)
        self.cancel = cancel or threading.Event()
        self.centre_um = tuple(centre_um) if centre_um is not None else tuple(self.manipulator.position_um())
        self.observations: list[Observation] = []
        self.validation_observations: list[Observation] = []
        self.distortion_observations: list[Observation] = []
        self._plan = grid_points(self.centre_um, self.span_um(), settings.grid)
        self._distortion_plan = self._sweep()
        self._validation_plan = grid_points(self.centre_um, self.span_um(), settings.validation, inset=0.5)

    # -- the volume -------------------------------------------------------
    @property
    def plan_um(self) -> np.ndarray:
        """(N, 3) the calibration positions the run will visit, in order (the manipulator's frame)."""
        return self._plan.copy()

    @property
    def validation_plan_um(self) -> np.ndarray:
        """(M, 3) the validation cuboid's positions, in order (the manipulator's frame)."""
        return self._validation_plan.copy()

    @property
    def distortion_plan_um(self) -> np.ndarray:
        """(K, 3) the sweep across the view for the radial distortion, in order."""
        return self._distortion_plan.copy()

    def _sweep(self) -> np.ndarray:
        nu, nv = self.settings.distortion_grid
        if nu < 2 or nv < 2:
            return np.empty((0, 3))
        shape = self._image_shape()
        um_per_px = self.rig.optics.um_per_px() if self.rig.optics is not None else 4.49
        free = [max(n * um_per_px - self.settings.jaw_extent_um - 200.0, 100.0) for n in (shape[1], shape[0])]
        fraction, most = self.settings.distortion_span_fraction, self.settings.distortion_max_span_um
        span = (min(fraction * free[0], most), min(fraction * free[1], most), 0.0)
        return grid_points(self.centre_um, span, (nu, nv, 1))

    def _jaw_heading(self) -> float | None:
        """The way this manipulator's jaw points in the images (the rig profile's; orients a full grid)."""
        heading = getattr(self.bench.profile, "jaw_heading", None)
        return None if heading is None else heading(self.name)

    def _image_shape(self) -> tuple[int, int]:
        cam = self.bench.cameras[0]
        return getattr(cam, "image_shape", None) or cam.grab().image.shape

    def zoom(self) -> float | None:
        optics = self.rig.optics
        return optics.zoom() if optics is not None else None

    def span_um(self) -> tuple[float, float, float]:
        optics = self.rig.optics
        shape = self._image_shape()
        um_per_px = optics.um_per_px() if optics is not None else 4.49
        fov = min(shape) * um_per_px
        free = max(fov - self.settings.jaw_extent_um - 200.0, 100.0)
        xy = self.settings.span_fraction * free
        zoom = self.zoom() or 1.0
        depth = self.settings.depth_um if self.settings.depth_um is not None else float(np.clip(300.0 / zoom, 40, 300))
        return (xy, xy, depth)

    # -- collecting -------------------------------------------------------
    def _check_cancel(self) -> None:
        if self.cancel.is_set():
            raise CalibrationCancelled(f"calibration of {self.name} cancelled after {len(self.observations)} "
                                       "calibration points; they are kept")

    def prepare(self) -> None:
        rig = self.rig
        rig.backlight.set_intensity_percent(0.0)
        rig.calibration_light.set_intensity_percent(100.0)
        moves = []
        for other, m in rig.manipulators.items():
            if other != self.name:
                moves += m.move_to_um(self.settings.park_um)
        for status in moves:
            status.wait(check=self._check_cancel)

    def _observe(self, target_um, hints: list[np.ndarray | None], *, move: bool = True) -> Observation:
        if move:
            for status in self.manipulator.move_to_um(tuple(float(v) for v in target_um)):
                status.wait(check=self._check_cancel)
            self.bench.clock.sleep(self.settings.settle_s)
        measured = tuple(self.manipulator.position_um())
        image_px, confidence, heading = [], [], []
        try:
            frames = self.bench.views()  # exposed after the move settled, the views together
        except DeviceError as exc:
            raise CalibrationInterrupted(
                f"a camera failed during calibration of {self.name} ({exc}); "
                f"{len(self.observations)} calibration and {len(self.validation_observations)} validation points "
                "are kept: fix the camera and resume, or solve with what there is") from exc
        for k, frame in enumerate(frames):
            hint = hints[k] if hints else None
            found = track_marker(frame.image, self.bench.profile.marker,
                                 near_px=None if hint is None else tuple(hint),
                                 min_confidence=self.settings.min_confidence, jaw_heading_deg=self._jaw_heading())
            image_px.append(None if found is None else found.designated_px)
            confidence.append(0.0 if found is None else found.confidence)
            # the jaw points along the pattern's rows: its column axis turned 90 degrees towards +v
            heading.append(None if found is None else (found.heading_deg + 90.0 + 180.0) % 360.0 - 180.0)
        return Observation(tuple(float(v) for v in target_um), measured, image_px, confidence, heading)

    def _capture(self, target_um, hints) -> Observation:
        """Another frame at the same position (no move)."""
        return self._observe(target_um, hints, move=False)

    def _hints(self, observations: list[Observation], target_um) -> list[np.ndarray | None]:
        """Where the marker should appear, from a quick DLT of what was seen so far."""
        hints: list[np.ndarray | None] = []
        for k in range(len(self.bench.cameras)):
            seen = [o for o in observations if o.image_px[k] is not None]
            if len(seen) < 2 * MIN_POINTS:
                hints.append(None)
                continue
            try:
                P = dlt([o.image_px[k] for o in seen], [o.measured_um for o in seen])
                hints.append(project(P, np.asarray([target_um]))[0])
            except BadInputError:
                hints.append(None)
        return hints

    def collect(self) -> None:
        """The calibration points; resumes where it stopped."""
        self.prepare()
        for i in range(len(self.observations), len(self._plan)):
            self._check_cancel()
            self.observations.append(self._observe(self._plan[i], self._hints(self.observations, self._plan[i])))
            self.progress("calibration", i + 1, len(self._plan))
        seen = self.observations + self.distortion_observations
        for i in range(len(self.distortion_observations), len(self._distortion_plan)):
            self._check_cancel()
            target = self._distortion_plan[i]
            self.distortion_observations.append(self._observe(target, self._hints(seen, target)))
            seen = self.observations + self.distortion_observations
            self.progress("distortion sweep", i + 1, len(self._distortion_plan))

    resume = collect  # after an interruption; ``run()`` again resumes the whole run the same way

    def collect_validation(self, cameras: list[CameraCalibration]) -> None:
        """The validation points; resumes where it stopped.  Each point is
        taken in frames until two agree within ``threshold_px`` in every view
        (their mean is kept; after ``max_frames``, the median of all): a
        marker misfound in one frame is not kept.
        A misfound marker could otherwise pass unseen along an epipolar line
        and count as a calibration error."""
        self.prepare()
        for i in range(len(self.validation_observations), len(self._validation_plan)):
            self._check_cancel()
            target = self._validation_plan[i]
            hints = [distort_points(_applied(c), project(c.P, np.asarray([target])))[0] for c in cameras]
            frames = [self._observe(target, hints)]
            agreed = None
            while agreed is None and len(frames) < self.settings.max_frames:
                frames.append(self._capture(target, hints))
                agreed = next((pair for pair in ((f, frames[-1]) for f in frames[:-1])
                               if _frames_agree(*pair, self.settings.threshold_px)), None)
            self.validation_observations.append(_median_observation(list(agreed) if agreed else frames))
            self.progress("validation", i + 1, len(self._validation_plan))

    # -- solving ----------------------------------------------------------
    def solve(self) -> list[CameraCalibration]:
        out = []
        for k, cam in enumerate(self.bench.cameras):
            seen = [(i, o) for i, o in enumerate(self.observations) if o.image_px[k] is not None]
            if len(seen) < MIN_POINTS:
                raise BadInputError(f"{cam.name} saw the marker at {len(seen)} of {len(self.observations)} "
                                    f"calibration points; at least {MIN_POINTS} are needed: check the calibration "
                                    "light, the focus and that the jaw stays in view")
            uv = np.array([o.image_px[k] for _i, o in seen])
            xyz = np.array([o.measured_um for _i, o in seen])
            solved = robust_dlt(uv, xyz, threshold_px=self.settings.threshold_px)
            shape = getattr(cam, "image_shape", None)
            distortion = self._distortion(k, uv[solved.inliers], xyz[solved.inliers], solved.P, shape) \
                if shape else None
            if distortion is not None and distortion.applied:  # P for the undistorted points
                uv = undistort_points(distortion.model, uv)
                solved = robust_dlt(uv, xyz, threshold_px=self.settings.threshold_px)
            residuals: list[float | None] = [None] * len(self.observations)
            d = np.linalg.norm(project(solved.P, xyz) - uv, axis=1)
            for (i, _o), di, ok in zip(seen, d, solved.inliers):
                residuals[i] = float(di) if ok else None
            rejected = [seen[j][0] for j in solved.rejected]  # indices into the observations
            solved = RobustSolve(P=solved.P, inliers=solved.inliers, rejected=rejected, error=solved.error)
            out.append(CameraCalibration(cam.name, solved.P, solved, distortion, residuals,
                                         model=cam.model, serial=cam.serial,
                                         jaw_heading_deg=_mean_heading(self.observations, k)))
        return out

    def _distortion(self, k: int, uv, xyz, P, shape) -> RadialDistortion:
        """The radial distortion from the volume's inliers and the sweep's points (those the volume's
        matrix does not reject as misfound markers: within 10 px of it, where a lens moves them a few)."""
        sweep = [o for o in self.distortion_observations if o.image_px[k] is not None]
        if sweep:
            su = np.array([o.image_px[k] for o in sweep])
            sx = np.array([o.measured_um for o in sweep])
            near = np.linalg.norm(project(P, sx) - su, axis=1) < 10.0 + 10 * self.settings.threshold_px
            uv, xyz = np.vstack([uv, su[near]]), np.vstack([xyz, sx[near]])
        return estimate_radial_distortion(uv, xyz, shape)

    def heading_problems(self, cameras: list[CameraCalibration], *, tolerance_deg: float = 30.0) -> list[str]:
        """Where the jaw was seen pointing against the rig profile's ``[marker] jaw_heading_deg``, one note
        per camera that disagrees by more than ``tolerance_deg`` (a full grid would be misoriented)."""
        expected = self._jaw_heading()
        out = []
        for c in cameras:
            if expected is None or c.jaw_heading_deg is None:
                continue
            off = abs((c.jaw_heading_deg - expected + 180.0) % 360.0 - 180.0)
            if off > tolerance_deg:
                out.append(f"{c.name} saw {self.name}'s jaw pointing {c.jaw_heading_deg:.0f} degrees in the image; "
                           f"the rig profile's [marker] jaw_heading_deg says {expected:.0f}: set it to what the "
                           "views show (a full dot grid is oriented by it)")
        return out

    def validate(self, cameras: list[CameraCalibration]) -> Validation | None:
        obs = self.validation_observations
        if not obs:
            return None
        complete = [o for o in obs if all(p is not None for p in o.image_px)]
        if not complete:
            raise BadInputError("no validation point was seen by every camera")
        truth = np.array([o.measured_um for o in complete])
        views = [undistort_points(_applied(c), np.array([o.image_px[k] for o in complete]))
                 for k, c in enumerate(cameras)]
        if len(cameras) >= 2:
            found = triangulate([c.P for c in cameras], views, refine=True)
            method = "triangulation"
        else:
            found = backproject_to_plane(cameras[0].P, views[0], truth[:, 2])
            method = "plane"
        errors = np.linalg.norm(found - truth, axis=1)
        return Validation(errors_um=[float(e) for e in errors], mean_um=float(errors.mean()),
                          max_um=float(errors.max()), points=len(complete), missed=len(obs) - len(complete),
                          method=method)

    def measure_tip(self, cameras: list[CameraCalibration]) -> tuple[float, float, float] | None:
        """Marker-to-tip offset at the centre of the volume (two or more cameras)."""
        if len(cameras) < 2:
            return None
        for status in self.manipulator.move_to_um(self.centre_um):
            status.wait(check=self._check_cancel)
        self.bench.clock.sleep(self.settings.settle_s)
        measured = np.array(self.manipulator.position_um())
        tips = []
        for k, frame in enumerate(self.bench.views()):
            image = frame.image
            hint = distort_points(_applied(cameras[k]), project(cameras[k].P, measured[None]))[0]
            marker = track_marker(image, self.bench.profile.marker, near_px=tuple(hint),
                                  jaw_heading_deg=self._jaw_heading())
            tip = None if marker is None else find_jaw_tip(image, marker)
            if tip is None:
                return None
            tips.append(undistort_points(_applied(cameras[k]), np.array([tip])))
        tip_um = triangulate([c.P for c in cameras], tips, refine=True)[0]
        return tuple(float(v) for v in tip_um - measured)

    def calibrate_rotary(self, cameras: list[CameraCalibration]) -> tuple[RotaryAxis | None, str | None]:
        """Follow a small bright feature on the sample through the stage angles."""
        rotary = self.rig.rotary
        if rotary is None:
            return None, "no rotary stage on this rig"
        if len(cameras) < 2:
            return None, "the rotary axis needs two cameras"
        rig = self.rig
        rig.calibration_light.set_intensity_percent(0.0)
        rig.backlight.set_intensity_percent(100.0)
        start_deg = rotary.position()
        angles = self.settings.rotary_angles_deg
        try:
            rotary.move_to_deg(angles[0]).wait(check=self._check_cancel)
            images = [f.image for f in self.bench.views()]
            um_per_px = self.rig.optics.um_per_px() if self.rig.optics is not None else 4.49

            def blobs_in(image):  # debris-sized: 8 .. 100 µm across (SPEC 6.4's largest trash particle)
                return bright_blobs(image, min_area_px=max(6, int(np.pi / 4 * (8 / um_per_px) ** 2)),
                                    max_area_px=int(np.pi / 4 * (100 / um_per_px) ** 2) + 10)

            blobs = [blobs_in(img) for img in images]
            if any(len(b) == 0 for b in blobs):
                return None, "no small bright feature (debris) in view to follow"
            h, w = images[0].shape
            centre = np.array([w / 2, h / 2])
            r = np.linalg.norm(blobs[0] - centre, axis=1)
            pick = int(np.argmin(np.abs(r - 0.25 * min(h, w))))
            first = blobs[0][pick]
            # the same feature in the other views: the one consistent with the first view's ray
            def ideal(k, uv):  # the seen pixels undistorted for the matrices
                return undistort_points(_applied(cameras[k]), np.asarray(uv, dtype=float).reshape(-1, 2))

            track = [first]
            for k in range(1, len(cameras)):
                pts = triangulate([cameras[0].P, cameras[k].P],
                                  [np.repeat(ideal(0, first), len(blobs[k]), 0), ideal(k, blobs[k])])
                err = np.linalg.norm(project(cameras[k].P, pts) - ideal(k, blobs[k]), axis=1) + \
                    np.linalg.norm(project(cameras[0].P, pts) - ideal(0, first), axis=1)
                track.append(blobs[k][int(np.argmin(err))])
            step_rad = np.radians(np.max(np.abs(np.diff(angles)))) if len(angles) > 1 else 0.1
            positions = [track]
            for angle in angles[1:]:
                self._check_cancel()
                rotary.move_to_deg(angle).wait(check=self._check_cancel)
                nxt = []
                for k, (cam, frame) in enumerate(zip(self.bench.cameras, self.bench.views())):
                    max_step = 2.0 * np.linalg.norm(positions[-1][k] - centre) * step_rad + 10.0
                    found = follow(positions[-1][k], blobs_in(frame.image), max_step)
                    if found is None:
                        return None, f"lost the feature at {angle:g} degrees in {cam.name}"
                    nxt.append(found)
                positions.append(nxt)
                self.progress("rotary axis", len(positions), len(angles))
            views = [ideal(k, np.array([p[k] for p in positions])) for k in range(len(cameras))]
            points = triangulate([c.P for c in cameras], views, refine=True)
            size_um = blob_minor_axis_px(images[0], first) * um_per_px
            return replace(fit_circle_3d(points, angles), feature_height_um=size_um), None
        finally:
            if not self.cancel.is_set():  # cancelled or stopped: nothing more moves
                rotary.move_to_deg(start_deg).wait()

    def run(self) -> ManipulatorCalibration:
        wall0, sim0 = time.perf_counter(), self.bench.clock.now()
        self.collect()
        cameras = self.solve()
        self.collect_validation(cameras)
        validation = self.validate(cameras)
        notes = self.heading_problems(cameras)
        tip = self.measure_tip(cameras)
        if tip is None:
            notes.append("marker-to-tip offset not measured: the jaw's tip was not found in every view")
        axis, why = self.calibrate_rotary(cameras)
        if why:
            notes.append(f"rotary axis not calibrated: {why}")
        optics = self.rig.optics
        return ManipulatorCalibration(
            manipulator=self.name, zoom=self.zoom(), um_per_px=optics.um_per_px() if optics else None,
            focus_steps=optics.focus_steps() if optics else None, cameras=cameras, observations=self.observations,
            validation=validation, marker_to_tip_um=tip, rotary_axis=axis, notes=notes,
            wall_s=time.perf_counter() - wall0, simulated_s=self.bench.clock.now() - sim0)

    def solve_partial(self) -> ManipulatorCalibration:
        """Solve with the observations collected so far (after an interruption)."""
        cameras = self.solve()
        validation = self.validate(cameras) if self.validation_observations else None
        optics = self.rig.optics
        return ManipulatorCalibration(
            manipulator=self.name, zoom=self.zoom(), um_per_px=optics.um_per_px() if optics else None,
            focus_steps=optics.focus_steps() if optics else None, cameras=cameras, observations=self.observations,
            validation=validation, marker_to_tip_um=None, rotary_axis=None, partial=True,
            notes=[f"partial: {len(self.observations)} of {len(self._plan)} calibration points, "
                   f"{len(self.validation_observations)} of {len(self._validation_plan)} validation points"])


def _mean_heading(observations: list[Observation], k: int) -> float | None:
    """The mean direction (degrees) the jaw was seen pointing in camera ``k``."""
    a = np.radians([o.jaw_heading_deg[k] for o in observations
                    if len(o.jaw_heading_deg) > k and o.jaw_heading_deg[k] is not None])
    if not len(a):
        return None
    return float(np.degrees(np.arctan2(np.sin(a).mean(), np.cos(a).mean())))


def _applied(camera) -> RadialModel | None:
    """The radial distortion a camera's matrix goes with (a bare P: none)."""
    return getattr(camera, "applied_distortion", None)


def _frames_agree(a: Observation, b: Observation, threshold_px: float) -> bool:
    for pa, pb in zip(a.image_px, b.image_px):
        if pa is None or pb is None or np.hypot(pa[0] - pb[0], pa[1] - pb[1]) > threshold_px:
            return False
    return True


def _median_observation(frames: list[Observation]) -> Observation:
    """Per view, the median of the frames (the mean of two)."""
    image_px, confidence = [], []
    for k in range(len(frames[0].image_px)):
        seen = [f.image_px[k] for f in frames if f.image_px[k] is not None]
        if len(seen) < 2 and len(frames) > 1:
            image_px.append(None)
        else:
            image_px.append(tuple(float(v) for v in np.median(np.array(seen), axis=0)))
        confidence.append(min(f.confidence[k] for f in frames))
    return Observation(frames[0].commanded_um, frames[0].measured_um, image_px, confidence)
