"""The calibration wizard's work on the session's worker thread, and the residuals it plots."""

from __future__ import annotations

import threading
import time

import numpy as np
from PySide6.QtCore import QObject, Signal

from fibrobot_core.calibration.camera_matrix import project
from fibrobot_core.errors import FibrobotError
from fibrobot_core.station.calibrating import (
    after_calibration,
    calibrate,
    check_marker,
    imaging_before,
    restore_imaging,
)

LIVE_FRAME_STEP = 4  # the run page's live frames: every 4th pixel (the marker positions stay full-frame)
LIVE_FRAME_INTERVAL_S = 0.5  # an extra frame for the run page at most this often (~25 ms a grab)


def _default_settings():
    from fibrobot_core.calibration.run import CalibrationSettings

    return CalibrationSettings()


class CalibrationJob(QObject):
    """Runs on the worker thread (its slots are connected with queued connections)."""

    progress = Signal(str, int, int)
    marker = Signal(list)  # per camera: (u, v) or None
    plan = Signal(object)  # dict: the positions the run will visit (see check_marker)
    tracked = Signal(str, int, list, object)  # phase, point index, per camera (u, v) or None, thinned frames or None
    done = Signal(object, object)  # ManipulatorCalibration or None, error text or None

    def __init__(self, session):
        super().__init__()
        self.session = session
        self.cancel = threading.Event()
        self.centres: dict[str, tuple] = {}  # manipulator -> the previewed grid's centre: the run visits that grid
        self.busy = ""  # what the job is doing on the worker now ("": nothing), read from the UI thread
        self.before: dict | None = None  # the optics and lights as the wizard found them

    def remember_imaging(self) -> None:
        """The optics and lights as they are before the wizard changes anything."""
        if self.session.station is not None:
            self.before = imaging_before(self.session.station)

    def restore_imaging(self) -> None:
        """Back to what :meth:`remember_imaging` found (the wizard cancelled)."""
        if self.before is None or self.session.station is None:
            return
        try:
            restore_imaging(self.session.station, self.before)
        except FibrobotError as exc:
            self.session.error.emit(f"the lights and optics not put back after the calibration wizard: {exc}")

    def _settings(self):
        return self.session.calibration_settings or _default_settings()

    def check_marker(self, name: str) -> None:
        self.busy = f"the marker check of {name}"
        try:
            plan, found = check_marker(self.session.station, name, self._settings())
            self.centres[name] = plan["centre_um"]
            self.plan.emit(plan)
        except FibrobotError as exc:
            found = [f"{exc}"]
        finally:
            self.busy = ""
        self.marker.emit(found)

    def run(self, name: str) -> None:

        station = self.session.station
        last_frame = [float("-inf")]  # the first point shows a frame at once
        runs = []

        def report(phase: str, k: int, n: int) -> None:
            self.progress.emit(phase, k, n)
            self.session.observe_motion(force=True)  # the devices table at each point (and while moving)
            run = runs[0]
            obs = {"calibration": run.observations, "validation": run.validation_observations}.get(phase)
            if not obs:
                return
            uv = [None if p is None else (float(p[0]), float(p[1])) for p in obs[-1].image_px]
            images = None
            now = time.monotonic()
            if now - last_frame[0] >= LIVE_FRAME_INTERVAL_S:  # where the jaw is now, for the operator's eye
                last_frame[0] = now
                try:
                    images = [np.ascontiguousarray(im[::LIVE_FRAME_STEP, ::LIVE_FRAME_STEP]) for im in station.grab()]
                except FibrobotError:
                    images = None  # the run's own grab will say what is wrong
            self.tracked.emit(phase, k - 1, uv, images)

        self.busy = f"the calibration run of {name}"
        try:
            cal = calibrate(station, name, self._settings(), centre_um=self.centres.get(name), cancel=self.cancel,
                            progress=report, observe=runs.append, on_poll=self.session.observe_motion)
            self.done.emit(cal, None)
        except FibrobotError as exc:
            self.done.emit(None, str(exc))
        except Exception as exc:  # noqa: BLE001 -- said in the wizard, not a traceback in the operator's face
            self.done.emit(None, f"{type(exc).__name__}: {exc}")
        finally:
            try:
                after_calibration(station)  # the grippers back where the sequences expect them
            except FibrobotError as exc:
                self.session.error.emit(f"after the calibration: {exc}")
            finally:
                self.busy = ""


def residuals_of(cal) -> list[dict]:
    """Per camera: the reprojection residual (px) of every calibration position the camera saw, split into
    those the solve kept and those it rejected: ``{"inliers": (indices, px), "rejected": (indices, px),
    "vectors": (N, 2) du, dv px}`` (indices into the run's observations)."""
    out = []
    for k, c in enumerate(cal.cameras):
        seen = [(i, o) for i, o in enumerate(cal.observations) if o.image_px[k] is not None]
        idx = np.array([i for i, _o in seen], dtype=int)
        if len(seen):
            uv = np.array([o.image_px[k] for _i, o in seen], dtype=float)
            xyz = np.array([o.measured_um for _i, o in seen], dtype=float)
            vec = uv - project(c.P, xyz)
        else:
            vec = np.zeros((0, 2))
        px = np.linalg.norm(vec, axis=1)
        bad = np.isin(idx, np.asarray(c.solve.rejected, dtype=int))
        out.append({"inliers": (idx[~bad], px[~bad]), "rejected": (idx[bad], px[bad]), "vectors": vec})
    return out


