"""The station behind Qt signals: one worker thread, the live-analysis scheduler, display reduction.

All station work runs on the session's worker thread (:meth:`RigSession.call`
hands it any function of the station); the station's psygnal events are
re-emitted as the Qt signals below, which queue to receivers on the UI
thread.  STOP ALL, pause, abort and a supervised answer go from the UI
thread straight to the station (they are thread-safe there), ahead of
anything queued.  The logic lives in :mod:`fibrobot_core.station`.
"""

from __future__ import annotations

import time
import traceback

from PySide6.QtCore import QObject, Qt, QThread, QTimer, Signal, Slot

from fibrobot_core.automation.control import SequenceControl
from fibrobot_core.automation.imaging_profile import ImagingProfileStore
from fibrobot_core.automation.warmup import warm_up_kernels
from fibrobot_core.errors import FibrobotError
from fibrobot_core.station.events import StationEvents
from fibrobot_core.station.grasp_session import GraspSession, SessionGoal
from fibrobot_core.station.station import CycleRefused, Station
from fibrobot_core.station.stop import StopLatch
from fibrobot_gui.live_frames import LiveFrames, yield_to_the_ui_thread


class Worker(QObject):
    """Lives on the session's thread: runs what is handed to it, and the live frames' timer."""

    def __init__(self, session: RigSession):
        super().__init__()
        self.s = session
        self.timer: QTimer | None = None

    @Slot(object)
    def call(self, job) -> None:
        fn, what = job
        self.s.working.emit(what)  # (the window shows it when it takes over 300 ms)
        try:
            fn()
        except FibrobotError as exc:
            self.s.error.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 -- an unexpected fault is shown, not a dead window
            self.s.error.emit(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")
        finally:
            self.s.working.emit("")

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


class RigSession(LiveFrames, QObject):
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
    frame_counts = Signal(dict)  # camera -> its grabbed, stale and dropped frames
    event = Signal(dict)
    step = Signal(str, int, int)
    proposal = Signal(object)  # supervised mode: a Proposal waiting for accept / reject / override
    status = Signal(str)
    error = Signal(str)
    live_counts = Signal(list)  # per camera (imaging setup): counts, um_per_px, saturated_percent, grey levels
    imaging = Signal(dict)
    mode_changed = Signal(str)
    vision_applied = Signal(object)
    stopped = Signal(str, list)  # why, problems met
    resumed = Signal()
    skips = Signal(list)  # the skip list's SkippedTargets, after each change
    test_samples = Signal(object, object)  # a running force test's new samples: displacement µm, force µN
    test_done = Signal(object, str, object)  # the test's result dict (None: no test ran), the outcome, the cause
    test_excluded = Signal(int, str)  # a test's id in the record, the operator's reason
    sensor_checked = Signal(object, object)  # a sensor check's document (None: not done), why not
    session_state = Signal(str, str)  # an auto-grasp session's "running" (its goal), "paused" or "ended" (why)
    session_progress = Signal(dict)  # successes, attempts, until_success, max_attempts
    working = Signal(str)  # what the worker thread has begun ("": done)
    open_failed = Signal(str)  # the rig could not open (why)
    _call = Signal(object)
    _close = Signal()

    FORWARDED = ("opened", "detection", "refused", "positions", "connections", "frame_counts", "imaging",
                 "mode_changed", "vision_applied", "run_started", "status", "error", "step", "proposal", "target",
                 "stopped", "resumed", "skips", "session_state", "session_progress")

    def __init__(self, *, mode: str = "dry-fiber", calibration=None, seed: int = 0, live_hz: float = 10.0,
                 calibration_settings=None, fast_sim: bool = False, profile=None, data=None, keep_runs: bool = True,
                 bring_up: bool = False, run_params=None):
        """``run_params``: the parameter tree the station starts with (``--preset`` / ``--params``;
        None: the defaults)."""
        super().__init__()
        self.options = dict(mode=mode, calibration=calibration, seed=seed, calibration_settings=calibration_settings,
                            profile=profile, data=data, keep_runs=keep_runs, allow_uncalibrated=True,
                            bring_up=bring_up, run_params=run_params)
        self.mode, self.fast_sim, self.live_hz = mode, fast_sim, live_hz
        self.calibration_settings = calibration_settings  # (the calibration wizard's runs too)
        self.control = SequenceControl()
        self.latch = StopLatch(self.control)  # made before the opening: STOP ALL then stops that too
        self.events = StationEvents()
        self.events.opened.connect(lambda state: setattr(self, "state", state))  # (before the UI hears of it)
        self.events.mode_changed.connect(lambda mode: setattr(self, "mode", mode))
        for name in self.FORWARDED:
            getattr(self.events, name).connect(getattr(self, name).emit)
        self.events.log.connect(self.event.emit)
        self.events.detected.connect(lambda d: self.detection.emit(d, 0.0))  # what the cycle saw, drawn
        self.events.frames_taken.connect(lambda _why, images: self.show_frames(images))
        self.events.step.connect(lambda *_: self._observe_motion(force=True))  # in the cycle, on the worker
        self.control.observer = self._observe_motion
        self.station: Station | None = None
        self.state = None  # the StationState last opened
        self._want_counts = False  # the imaging setup wizard's counts with each live analysis
        self._vision_params = None
        self.supervised = False
        self.busy = False
        self.grasp_session: GraspSession | None = None  # the last auto-grasp session (a paused one resumes)
        self.start_live_frames()
        self.thread = QThread()
        self.thread.setObjectName("fibrobot-rig")
        self.worker = Worker(self)
        self.worker.moveToThread(self.thread)
        self._call.connect(self.worker.call)
        # closing waits for the worker to let go of the rig (an abort first ends any cycle)
        self._close.connect(self.worker.close, Qt.ConnectionType.BlockingQueuedConnection)
        self.thread.start()

    # -- state the widgets read ---------------------------------------------------------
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
    def call(self, fn, what: str = "working") -> None:
        """``fn()`` on the worker thread (its errors come back as ``error``); ``what`` it does, for the
        window's busy indicator."""
        self._call.emit((fn, what))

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
        self.call(run, method.replace("_", " "))

    def start(self) -> None:
        def open_or_say():
            try:
                self._open()
            except Exception as exc:
                self.open_failed.emit(str(exc))
                raise
        self.call(open_or_say, "opening the rig")

    def _open(self) -> None:
        yield_to_the_ui_thread()  # this thread, and the rig's threads it starts
        t = time.perf_counter()
        self.status.emit("preparing the analysis (its kernels compile once per machine, then load from the cache)…")
        warm = warm_up_kernels()  # the first Detect is then as fast as the next
        self.status.emit(f"analysis ready in {warm.seconds:.1f} s ({warm.compiled} kernels compiled)")
        self.status.emit(f"opening the rig ({self.mode})" + (
            "; the simulated rig is left as it powered up (--bring-up)" if self.options.get("bring_up")
            else "; the simulated rig is calibrated if no calibration is stored…"))
        self.station = Station(control=self.control, events=self.events, latch=self.latch, **self.options)
        if self._vision_params is not None:  # set before the opening (else the station's own: --params, a profile)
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

    # -- requests from the window ----------------------------------------------------------------
    def detect(self) -> None:
        def run():
            images = self.station.grab()
            self.show_frames(images)
            self.station.detect(images)  # (its detection event is forwarded)
        self.call(run, "detecting")

    def autograsp(self, new_sample: bool = True, goal: SessionGoal | None = None) -> None:
        """Auto-grasp: a session towards ``goal`` (default: one cycle) on the sample on the stage, each
        cycle's result as ``finished``; a paused session (a stop, a fault, Abort) resumes with its counts,
        towards ``goal`` as set now.  A new session on the simulated rig starts on a new sample."""
        goal = goal or SessionGoal(1, 1)

        def run():
            self.busy = True
            station = self.station
            try:
                gs = self.grasp_session
                if (gs is not None and gs.station is station and gs.mode == station.mode and gs.state == "paused"
                        and gs.cycles):
                    gs.goal, gs.supervised = goal, self.supervised
                else:
                    # a cycle that will be refused moves nothing, not even the stage's reset for a new sample
                    # (a real rig's sample is the one on the holder)
                    if new_sample and station.simulated and station.refuse_cycle() is None:
                        station.new_sample()
                    gs = self.grasp_session = GraspSession(station, goal, supervised=self.supervised,
                                                           on_cycle=self.finished.emit)  # (after the run folder)
                gs.run()
                if gs.refusal is not None and not gs.cycles:  # refused before anything moved: said as before
                    raise gs.refusal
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
                station.report_devices()
        self.call(run, "auto-grasp session")

    def force_test(self, kind: str, params=None, metadata: dict | None = None) -> None:
        """One cycle on the sample on the stage, then a ``kind`` force test on
        what it grasped; its samples as ``test_samples``, its end as ``test_done`` (and the cycle's ``finished``)."""
        from fibrobot_core.automation.force_tests import MODE_OF_KIND, ForceTest

        def run():
            self.busy = True
            station = self.station
            try:
                if station.mode != MODE_OF_KIND[kind]:
                    raise FibrobotError(f"a {kind} test runs in the {MODE_OF_KIND[kind]} mode; the rig is in "
                                        f"{station.mode}: switch the mode (Mode menu) first")
                if metadata is not None and station.run is not None:
                    station.run.write_sample_metadata(metadata)
                test = ForceTest(kind, params, on_samples=self.test_samples.emit)  # on the sample on the stage
                result = station.cycle(test=test)
                self.finished.emit(result)
                self.test_done.emit(result.test, result.outcome, result.cause)
            except FibrobotError as exc:
                self.test_done.emit(None, "refused", str(exc))
                raise
            except Exception as exc:
                self.test_done.emit(None, "failed", f"{type(exc).__name__}: {exc}")
                raise
            finally:
                self.busy = False
                station.report_devices()
        self.call(run, f"the {kind} test")

    def check_sensors(self) -> None:
        """The sensor check before a session (``Station.check_sensors``), its document as ``sensor_checked``."""
        def run():
            self.busy = True
            try:
                if self.station is None:
                    raise FibrobotError("the rig is not open yet")
                check = self.station.check_sensors()
                self.sensor_checked.emit(check.to_document(), None)
            except FibrobotError as exc:
                self.sensor_checked.emit(None, str(exc))
                raise
            except Exception as exc:
                self.sensor_checked.emit(None, f"{type(exc).__name__}: {exc}")
                raise
            finally:
                self.busy = False
                if self.station is not None:
                    self.station.report_devices()
        self.call(run, "the sensor check")

    def exclude_test(self, test_id: int, reason: str) -> None:
        """The operator's exclusion of test ``test_id`` of this run from the statistics, with the reason."""
        def run():
            if self.station is None or self.station.run is None:
                raise FibrobotError("no run is recording: the test cannot be excluded")
            self.station.run.record.exclude_test(test_id, reason)
            self.test_excluded.emit(test_id, reason)
        self.call(run, "excluding a test")

    def clear_skips(self) -> None:
        """The operator's Clear: every skipped target may be chosen again (at once, also mid-session)."""
        if self.station is not None:
            self.station.clear_skips()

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
        self.call(lambda: [self.status.emit(f"reconnect: {line}") for line in self.station.recover()],
                  "reconnecting")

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
        self.call(run, f"switching to the {mode} mode")

    def reference(self, axes: list[str] | None = None) -> None:
        """Find the reference marks of ``axes`` (None: every axis) on the worker thread; the window's
        state follows (cycles are refused while an axis is unreferenced)."""
        def run():
            if self.station is None:
                raise FibrobotError("the rig is not open yet")
            try:
                self.station.reference(axes)
            except FibrobotError as exc:
                raise FibrobotError(f"referencing: {exc}") from exc
            finally:
                self.events.opened.emit(self.station.state())
                self.station.report_devices()
        self.call(run, "referencing")

    def new_run(self) -> None:
        self.on_station("new_run", then_devices=False, failed="new run folder")

    def use_calibration(self, path) -> None:
        self.on_station("use_calibration", str(path), failed="the new calibration is not used")

    def set_imaging(self, changes: dict | None = None, **more) -> None:
        """zoom, focus_steps, exposure_us, gain_db, backlight_percent: set on the worker thread."""
        self.on_station("set_imaging", {**(changes or {}), **more}, then_devices=False, failed="imaging")

    # -- at once, from the UI thread ------------------------------------------------------------
    def stop_all(self) -> list[str]:
        """Every axis stopped and the running procedure aborted, at once (not queued)."""
        if self.station is None:  # (the opening: the rig is stopped as soon as it is open, and it ends)
            problems = self.latch.trip("STOP ALL pressed")
            self.stopped.emit("STOP ALL pressed", problems)
            return problems
        return self.station.stop_all()

    def resume(self) -> None:
        if self.station is not None:
            self.station.resume()
        elif self.latch.clear():
            self.resumed.emit()

    def submit(self, decision) -> None:
        """The operator's answer to the waiting proposal."""
        if self.station is not None:
            self.station.submit(decision)

    def pause(self, on: bool) -> None:
        (self.control.pause if on else self.control.resume)()

    def abort(self) -> None:
        """The running cycle ends in the safe state and the session pauses (also between two cycles)."""
        gs = self.grasp_session
        if gs is not None and gs.state == "running":
            gs.request_pause("Abort pressed")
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
