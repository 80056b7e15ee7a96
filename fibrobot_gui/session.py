"""The station behind Qt signals: one worker thread, the live-analysis scheduler, display reduction.

All station work runs on the session's worker thread (:meth:`RigSession.call`
hands it any function of the station); the station's psygnal events are
re-emitted as the Qt signals below, which queue to receivers on the UI
thread.  STOP ALL, pause, abort and a supervised answer go from the UI
thread straight to the station (they are thread-safe there), ahead of
anything queued.  The logic lives in :mod:`fibrobot_core.station`.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
from PySide6.QtCore import QObject, Qt, QThread, QTimer, Signal, Slot

from fibrobot_core.automation.control import SequenceControl
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.station.events import StationEvents
from fibrobot_core.station.station import CycleRefused, Station
from fibrobot_core.station.views import analyze_files, analyze_views, pixel_sizes_um
from fibrobot_core.vision.imaging_profile import ImagingProfileStore
from fibrobot_gui.overlays import ViewOverlay, live_overlay

LIVE_ANALYSIS_HZ = 5.0  # at most, per camera: the overlays' rate (>= 4 Hz); the rest of two cores draws
BACKGROUND_NICE = 5  # the rig's and the analysis' threads yield the processor to the UI thread's
POSITIONS_S, MOTION_POSITIONS_S = 0.5, 0.2  # the positions beside the live frames, and while a sequence moves


def yield_to_the_ui_thread() -> None:
    """Lower the calling thread's scheduling priority (Linux: per thread; threads it starts inherit
    it), so drawing is not kept waiting behind computation on two shared cores; elsewhere a no-op."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), BACKGROUND_NICE)
    except (AttributeError, OSError):
        pass


class Worker(QObject):
    """Lives on the session's thread: runs what is handed to it, and the live frames' timer."""

    def __init__(self, session: RigSession):
        super().__init__()
        self.s = session
        self.timer: QTimer | None = None

    @Slot(object)
    def call(self, fn) -> None:
        try:
            fn()
        except FibrobotError as exc:
            self.s.error.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 -- an unexpected fault is shown, not a dead window
            self.s.error.emit(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")

    def start_timer(self) -> None:
        self.timer = QTimer()
        self.timer.timeout.connect(self.s._grab)
        self.timer.start(int(1000 / self.s.live_hz))

    @Slot()
    def close(self) -> None:
        if self.timer is not None:
            self.timer.stop()
            self.timer = None  # released here, on the thread it belongs to
        self.s._close_station()


class RigSession(QObject):
    opened = Signal(object)  # StationState
    frames = Signal(list, object)  # images reduced for the screen; {"shape": full (h, w), "t_grab": delivered}
    detection = Signal(object, float)  # Detection, seconds
    live_objects = Signal(list, list, float)  # each camera's AnalysisResult (2D), its ViewOverlay, seconds
    finished = Signal(object)  # CycleResult
    target = Signal(object)  # a cycle's chosen Candidate (again after the stage's turn)
    offline = Signal(list, list, list, list, float)  # paths, images, AnalysisResults, ViewOverlays, seconds
    run_started = Signal(str)
    refused = Signal(str)  # an auto-grasp that could not start (why)
    positions = Signal(dict)
    connections = Signal(dict)  # controller -> connected
    event = Signal(dict)
    step = Signal(str, int, int)
    proposal = Signal(object)  # supervised mode: a Proposal waiting for accept / reject / override
    status = Signal(str)
    error = Signal(str)
    live_counts = Signal(list)  # per camera (imaging setup): counts, um_per_px, saturated_percent, grey levels
    imaging = Signal(dict)
    mode_changed = Signal(str)
    vision_applied = Signal(object)
    stopped = Signal(str, list)
    _call = Signal(object)
    _close = Signal()

    FORWARDED = ("opened", "detection", "refused", "positions", "connections", "imaging", "mode_changed",
                 "vision_applied", "run_started", "status", "error", "step", "proposal", "target", "stopped")

    def __init__(self, *, mode: str = "dry-fiber", calibration=None, seed: int = 0, live_hz: float = 10.0,
                 calibration_settings=None, fast_sim: bool = False, profile=None, data=None, keep_runs: bool = True):
        super().__init__()
        self.options = dict(mode=mode, calibration=calibration, seed=seed, calibration_settings=calibration_settings,
                            profile=profile, data=data, keep_runs=keep_runs, allow_uncalibrated=True)
        self.mode, self.fast_sim, self.live_hz = mode, fast_sim, live_hz
        self.calibration_settings = calibration_settings  # (the calibration wizard's runs too)
        self.control = SequenceControl()
        self.events = StationEvents()
        self.events.opened.connect(self._remember)  # (before the UI hears of it)
        self.events.mode_changed.connect(self._mode)
        for name in self.FORWARDED:
            getattr(self.events, name).connect(getattr(self, name).emit)
        self.events.log.connect(self.event.emit)
        self.events.detected.connect(lambda d: self.detection.emit(d, 0.0))  # what the cycle saw, drawn
        self.events.frames_taken.connect(lambda _why, images: self.show_frames(images))
        self.events.step.connect(lambda *_: self._observe_motion(force=True))  # in the cycle, on the worker
        self.control.observer = self._observe_motion
        self.station: Station | None = None
        self.state = None  # the StationState last opened
        self.live_analysis = False
        self.live_view = True  # False: the views hold what was put there (offline images)
        self._want_counts = False  # the imaging setup wizard's counts with each live analysis
        self._vision_params = None
        self.supervised = False
        self.busy = False
        self._latest = None  # (images, pixel sizes) waiting for the analysis loop
        self._latest_lock = threading.Lock()
        self._analysis = None  # the live analysis loop in flight (a Future)
        self._live_error = ""  # the last live-analysis error said (not repeated at 5 Hz)
        self._at = {"positions": 0.0, "observed": 0.0, "analysis": 0.0}
        self.pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="fibrobot-analysis",
                                       initializer=yield_to_the_ui_thread)
        self.dispatch = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fibrobot-live",
                                           initializer=yield_to_the_ui_thread)
        self.display_px = (1226, 1028)  # (w, h) device pixels of the largest camera view, set by the window
        self.thread = QThread()
        self.thread.setObjectName("fibrobot-rig")
        self.worker = Worker(self)
        self.worker.moveToThread(self.thread)
        self._call.connect(self.worker.call)
        # closing waits for the worker to let go of the rig (an abort first ends any cycle)
        self._close.connect(self.worker.close, Qt.ConnectionType.BlockingQueuedConnection)
        self.thread.start()

    # -- state the widgets read ---------------------------------------------------------
    def _remember(self, state) -> None:
        self.state = state

    def _mode(self, mode: str) -> None:
        self.mode = mode

    @property
    def vision_params(self):
        return self._vision_params if self.station is None else self.station.vision_params

    @vision_params.setter
    def vision_params(self, params) -> None:
        self._vision_params = params
        if self.station is not None:
            self.station.vision_params = params

    @property
    def want_counts(self) -> bool:
        return self._want_counts

    @want_counts.setter
    def want_counts(self, on: bool) -> None:
        self._want_counts = on
        if self.station is not None:
            self.station.imaging.zoom_locked = "the imaging setup is open for this zoom: finish or cancel it first" \
                if on else ""

    @property
    def imaging_store(self) -> ImagingProfileStore | None:
        return None if self.station is None else self.station.imaging.store

    # -- the worker thread -----------------------------------------------------------------
    def call(self, fn) -> None:
        """``fn()`` on the worker thread (its errors come back as ``error``)."""
        self._call.emit(fn)

    def on_station(self, method: str, *args, then_devices: bool = True, failed: str = "", **kwargs) -> None:
        """``station.<method>(*args)`` on the worker thread, then the devices reported again; an error
        is said after ``failed`` (what did not happen), or after the method's name."""
        def run():
            if self.station is None:
                raise FibrobotError("the rig is not open yet")
            try:
                getattr(self.station, method)(*args, **kwargs)
            except FibrobotError as exc:
                raise FibrobotError(f"{failed or method.replace('_', ' ')}: {exc}") from exc
            finally:
                if then_devices:
                    self.station.report_devices()
        self.call(run)

    def start(self) -> None:
        self.call(self._open)

    def _open(self) -> None:
        yield_to_the_ui_thread()  # this thread, and the rig's threads it starts
        t = time.perf_counter()
        self.status.emit(f"opening the rig ({self.mode}); the simulated rig is calibrated if no calibration is stored…")
        self.station = Station(control=self.control, events=self.events, **self.options)
        self.station.vision_params = self._vision_params
        self.want_counts = self._want_counts
        if not self.fast_sim:
            self.station.pace()  # prepared: from here on motion takes its time
        self.station.imaging.report(self.station.zoom)
        self.status.emit(f"rig ready in {time.perf_counter() - t:.1f} s")
        self.events.opened.emit(self.station.state())
        self.worker.start_timer()
        self.station.report_devices()

    def _close_station(self) -> None:
        if self._analysis is not None:  # the rig is let go of only when no analysis reads it
            try:
                self._analysis.result(timeout=30)
            except Exception:  # noqa: BLE001 -- already said by the loop
                pass
        if self.station is not None:
            self.station.close()
            self.station = None

    # -- live frames and their analysis -----------------------------------------------------
    def _grab(self) -> None:
        st = self.station
        if st is None or self.busy:
            return
        try:
            if time.monotonic() - self._at["positions"] > POSITIONS_S:
                self._at["positions"] = time.monotonic()
                st.report_devices()
            if not self.live_view:  # offline images shown: the cameras wait
                return
            images, t_frame = st.grab_timed()
            self.show_frames(images, t_frame)
            if self.live_analysis:  # beside the acquisition, on the newest frames
                try:
                    sizes = pixel_sizes_um(st, [im.shape for im in images])  # the optics read on their thread
                except BadInputError as exc:
                    self._say_live_error(str(exc))
                    return
                with self._latest_lock:
                    self._latest = (images, sizes)
                if self._analysis is None or self._analysis.done():
                    self._analysis = self.dispatch.submit(self._analysis_loop)
        except FibrobotError as exc:
            self.error.emit(str(exc))

    def _say_live_error(self, text: str) -> None:
        if text and text != self._live_error:  # said once, not at the frame rate
            self.error.emit(f"live analysis: {text}")
        self._live_error = text

    def _analysis_loop(self) -> None:
        """The newest frames analysed, again as soon as newer ones are there (at most
        LIVE_ANALYSIS_HZ), until none are waiting or live analysis is switched off."""
        while self.live_analysis and self.live_view and not self.busy and self.station is not None:
            with self._latest_lock:
                latest, self._latest = self._latest, None
            if latest is None:
                return
            wait = self._at["analysis"] + 1.0 / LIVE_ANALYSIS_HZ - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            self._at["analysis"] = time.monotonic()
            try:
                self.analyze_views(*latest)
            except Exception as exc:  # noqa: BLE001 -- on a pool thread: said, never lost in a future
                self.error.emit(f"live analysis: {type(exc).__name__}: {exc}")
                return

    def analyze_views(self, images, sizes=None) -> None:
        t = time.perf_counter()
        out = analyze_views(self.station, images, self.pool, sizes=sizes, counting=self._want_counts)
        self._say_live_error("; ".join(f"camera {k + 1}: {a.error}" for k, a in enumerate(out) if a.error))
        if not self.live_view:  # offline images are shown now: these frames' overlays would cover them
            return
        overlays = [ViewOverlay() if a.result is None else live_overlay(a.result) for a in out]
        self.live_objects.emit([a.result for a in out], overlays, time.perf_counter() - t)
        if self._want_counts:
            self.live_counts.emit([a.stats for a in out])

    def show_frames(self, images, t_grab: float | None = None) -> None:
        """The frames reduced (area-averaged) to about the size the views show them at, so the UI thread
        draws a few hundred thousand pixels, not ten million (the views keep full-frame coordinates)."""
        out = []
        for im in images:
            h, w = im.shape[:2]
            dw, dh = self.display_px
            f = min(1.0, max(0.1, min(dw / w, dh / h)))
            if f < 0.999:
                im = cv2.resize(im, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
            out.append(np.ascontiguousarray(im))
        self.frames.emit(out, {"shape": images[0].shape[:2], "t_grab": time.monotonic() if t_grab is None else t_grab})

    def _observe_motion(self, force: bool = False) -> None:
        """While a sequence moves the axes (the worker is in it): the positions at 5 Hz and at every step."""
        now = time.monotonic()
        if self.station is not None and (force or now - self._at["observed"] >= MOTION_POSITIONS_S):
            self._at["observed"] = now
            try:
                self.positions.emit(self.station.positions())
            except FibrobotError:
                pass  # the sequence meets a lost device itself, and says so

    # -- requests from the window ----------------------------------------------------------------
    def detect(self) -> None:
        def run():
            images = self.station.grab()
            self.show_frames(images)
            t = time.perf_counter()
            self.detection.emit(self.station.detect(images), time.perf_counter() - t)
        self.call(run)

    def autograsp(self, new_sample: bool = True) -> None:
        def run():
            self.busy = True
            try:
                if new_sample and self.station.simulated:  # (a real rig's is the one on the holder)
                    self.station.new_sample()
                result = self.station.cycle(supervised=self.supervised)
            except CycleRefused:
                raise  # (the station said why: refused)
            except FibrobotError as exc:
                self.refused.emit(str(exc))
                raise
            except Exception as exc:
                self.refused.emit(f"{type(exc).__name__}: {exc}")  # the button ready again
                raise
            finally:
                self.busy = False
                self.station.report_devices()
            self.finished.emit(result)  # (after the run folder and the record have it)
        self.call(run)

    def jog(self, axis: str, step: float) -> None:
        self.on_station("jog", axis, step, failed=f"jog {axis}")

    def move_to(self, axis: str, target: float) -> None:
        self.on_station("move_to", axis, target, failed=f"move {axis}")

    def gripper(self, name: str, open_: bool) -> None:
        self.on_station("gripper", name, open_, failed=f"gripper {name}")

    def reconnect(self) -> None:
        if self.station is None:  # the rig did not open (e.g. a controller unplugged): try again
            self.start()
            return
        self.call(lambda: [self.status.emit(f"reconnect: {line}") for line in self.station.recover()])

    def set_mode(self, mode: str) -> None:
        def run():
            if self.busy:
                return
            self.status.emit(f"switching to the {mode} mode…")
            try:
                self.station.set_mode(mode)
            except FibrobotError as exc:
                kept = self.station.mode
                self.events.mode_changed.emit(kept)  # whatever the rig is in now
                raise FibrobotError(f"mode not changed: {exc}" if kept != mode else f"mode {mode}: {exc}") from exc
            missing = self.station.missing
            self.status.emit(f"mode {mode}" + (f"; {', '.join(missing)} not calibrated" if missing else ""))
        self.call(run)

    def new_run(self) -> None:
        self.on_station("new_run", then_devices=False, failed="new run folder")

    def use_calibration(self, path) -> None:
        self.on_station("use_calibration", str(path), failed="the new calibration is not used")

    def set_imaging(self, changes: dict | None = None, **more) -> None:
        """zoom, focus_steps, exposure_us, gain_db, backlight_percent: set on the worker thread."""
        self.on_station("set_imaging", {**(changes or {}), **more}, then_devices=False, failed="imaging")

    def analyze_files(self, paths, um_per_px: float | None = None) -> None:
        """Offline analysis of image files; the live view pauses while they are shown."""
        self.live_view = False
        paths = [str(p) for p in paths]

        def run():
            with self._latest_lock:
                self._latest = None  # frames waiting for the live analysis: not drawn over these
            t = time.perf_counter()
            try:
                images, results = analyze_files(self.station, paths, self.pool, um_per_px)
            except FibrobotError as exc:
                raise FibrobotError(f"offline analysis: {exc}") from exc
            self.offline.emit(paths, images, results, [live_overlay(r) for r in results], time.perf_counter() - t)
        self.call(run)

    # -- at once, from the UI thread ------------------------------------------------------------
    def stop_all(self) -> list[str]:
        """Every axis stopped and the running procedure aborted, at once (not queued)."""
        if self.station is None:
            self.control.abort("STOP ALL pressed")
            return ["the rig is not open yet"]
        return self.station.stop_all()

    def resume(self) -> None:
        if self.station is not None:
            self.station.resume()

    def submit(self, decision) -> None:
        """The operator's answer to the waiting proposal."""
        if self.station is not None:
            self.station.submit(decision)

    def pause(self, on: bool) -> None:
        (self.control.pause if on else self.control.resume)()

    def abort(self) -> None:
        self.control.abort("Abort pressed")

    def shutdown(self, timeout_ms: int = 10000) -> None:
        if not self.thread.isRunning():
            return
        self.control.abort("the application is closing")
        self._close.emit()
        self.thread.quit()
        self.thread.wait(timeout_ms)
        self.dispatch.shutdown(wait=True)
        self.pool.shutdown(wait=True)


def centerlines_of(detection) -> list[tuple[np.ndarray, float, str]]:
    """(centerline µm, width µm, kind) of each candidate and each bond's second fiber."""
    out = []
    for c in detection.candidates:
        out.append((c.centerline_um, c.width_um, c.kind))
        if c.secondary_um is not None:
            out.append((c.secondary_um, c.width_um, "bond"))
    return out
