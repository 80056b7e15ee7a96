"""The rig session: the core's bench, calibrations and sequences behind Qt signals.

Everything that touches the hardware or computes runs on one worker thread
(the UI thread only draws what the signals bring); Stop-all is the exception:
it goes straight from the UI thread to the controllers (the transport lets a
stop ahead of anything queued) and aborts the sequence.
"""

from __future__ import annotations

import time
import traceback
from pathlib import Path

import numpy as np
from PySide6.QtCore import QObject, Qt, QThread, QTimer, Signal, Slot

from fibrobot_core.automation.control import SequenceControl
from fibrobot_core.automation.sequence import SequenceEvents
from fibrobot_core.errors import BadInputError, FibrobotError

LIVE_ANALYSIS_HZ = 5.0  # at most, per camera: the overlays' rate (issue 8: >= 4 Hz); the rest of two
#                        cores goes to acquisition and drawing


BACKGROUND_NICE = 5  # the rig's and the analysis' threads yield the processor to the UI thread's


def yield_to_the_ui_thread() -> None:
    """Lower the calling thread's scheduling priority (Linux: per thread; threads it starts inherit
    it), so drawing is not kept waiting behind computation on two shared cores; elsewhere a no-op."""
    import os
    import threading

    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), BACKGROUND_NICE)
    except (AttributeError, OSError):
        pass


class _Recorder:
    """The cycle's recorder: frames and events go to the UI (and the run folder, if any)."""

    def __init__(self, session: RigSession, run=None):
        self.session, self.run = session, run

    def event(self, doc: dict) -> None:
        self.session.event.emit(doc)
        if self.run is not None:
            self.run.event(doc)

    def frames(self, why: str, images, metadata: dict) -> None:
        self.session.show_frames(images)
        if self.run is not None:
            self.run.frames(why, images, metadata)


class Worker(QObject):
    """Lives on the session's thread; its slots run there."""

    def __init__(self, session: RigSession):
        super().__init__()
        self.s = session
        self.auto = None
        self.timer: QTimer | None = None
        self._analysis = None  # the live analysis loop in flight (a Future)
        self._latest = None  # (images, pixel sizes) waiting for the analysis loop
        import threading

        self._latest_lock = threading.Lock()
        self._live_error = ""  # the last live-analysis error said (not repeated at 5 Hz)

    @Slot(str, object)
    def open(self, mode: str, calibration) -> None:
        from fibrobot_core.automation.autograsp import Autograsp

        s = self.s
        yield_to_the_ui_thread()  # this thread, and the rig's threads it starts
        try:
            s.status.emit(f"opening the rig ({mode}); the simulated rig is calibrated if no calibration is stored…")
            t = time.perf_counter()
            # on a real rig the application opens without calibrations too: they are made in the wizard
            self.auto = Autograsp(mode, profile=s.profile, calibration=calibration, control=s.control, events=s.events,
                                  progress=lambda m: s.status.emit(m),
                                  calibration_settings=s.calibration_settings, allow_uncalibrated=True)
            if calibration is None:
                self.keep_calibrations([c for c in self.auto.calibrations.values() if c.path is None])
            if s.run_dir is not None:  # every run of the application leaves its run folder
                from fibrobot_core.automation.run_folder import RunFolder

                s.run = RunFolder(Path(s.run_dir), mode)
                s.run.write_setup(profile=self.auto.profile, calibrations=self.auto.calibrations,
                                  params=self.auto.params, mode=mode)
                s.status.emit(f"run folder {s.run.folder}")
            if self.auto.bench.simulated:
                self.auto.new_sample(s.seed)
            else:
                s.status.emit(f"real rig {self.auto.profile.name}: nothing moves until you jog or auto-grasp"
                              + (f"; {', '.join(self.auto.missing)} not calibrated at zoom {self.auto.zoom:g} "
                                 "(Rig > Calibrate)" if self.auto.missing else ""))
            if self.auto.bench.virtual_time and not s.fast_sim:
                self.auto.bench.clock.pace()  # prepared: from here on motion takes its time
            self.apply_zoom_profile()
            self.imaging_state()
            s.status.emit(f"rig ready in {time.perf_counter() - t:.1f} s")
            s.opened.emit(self.auto.frames, self.auto.image_shape)
            self.timer = QTimer()
            self.timer.timeout.connect(self.grab)
            self.timer.start(int(1000 / s.live_hz))
            self.positions()
        except FibrobotError as exc:
            s.error.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 -- an unexpected fault is shown, not a dead window
            s.error.emit(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")

    def keep_calibrations(self, made: list) -> None:
        """Calibrations the simulated rig just made, kept in the session's store for the next start."""
        if self.s.store_folder is None or not made:
            return
        from fibrobot_core.calibration.store import CalibrationStore

        store = CalibrationStore(self.s.store_folder)
        for cal in made:
            store.save(cal.document)

    @Slot()
    def grab(self) -> None:
        if self.auto is None or self.s.busy:
            return
        try:
            now = time.monotonic()
            if now - getattr(self, "_positions_at", 0.0) > 0.5:  # the positions at 2 Hz beside the frames
                self._positions_at = now
                self.positions()
            if not self.s.live_view:  # offline images shown: the cameras wait
                return
            images, t_frame = [], None
            for cam in self.auto.bench.cameras:
                images.append(cam.grab().image)
                t_frame = t_frame or time.monotonic()  # the first frame delivered (a camera paces its grabs)
            self.s.show_frames(images, t_frame)
            if self.s.live_analysis:
                # the analysis runs beside the acquisition (the frames keep their rate), on the newest
                # frames: handed over here, taken by the analysis loop as soon as it is free
                try:
                    sizes = self.pixel_sizes_um([im.shape for im in images])  # the optics read here, on their thread
                except BadInputError as exc:
                    if str(exc) != self._live_error:  # said once, not at the frame rate
                        self._live_error = str(exc)
                        self.s.error.emit(f"live analysis: {exc}")
                    return
                with self._latest_lock:
                    self._latest = (images, sizes)
                pending = self._analysis
                if pending is None or pending.done():
                    self._analysis = self.s.dispatch.submit(self._analysis_loop)
        except FibrobotError as exc:
            self.s.error.emit(str(exc))

    def _analysis_loop(self) -> None:
        """On the live dispatcher: analyse the newest frames, again as soon as newer ones are there
        (at most LIVE_ANALYSIS_HZ), until none are waiting or live analysis is switched off."""
        while self.s.live_analysis and self.s.live_view and not self.s.busy:
            with self._latest_lock:
                latest, self._latest = self._latest, None
            if latest is None:
                return
            wait = getattr(self, "_analysis_at", 0.0) + 1.0 / LIVE_ANALYSIS_HZ - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            self._analysis_at = time.monotonic()
            try:
                self.analyze_views(*latest)
            except Exception as exc:  # noqa: BLE001 -- on a pool thread: said, never lost in a future
                self.s.error.emit(f"live analysis: {type(exc).__name__}: {exc}")
                return

    def pixel_sizes_um(self, shapes) -> list[float]:
        """Each view's pixel footprint on the glass from its calibration, scaled by the zoom when the
        optics have been zoomed since (the calibration's own zoom gives it exactly)."""
        from fibrobot_core.automation.targets import pixel_size_on_glass

        optics = self.auto.bench.rig.optics
        if self.auto.frames is None:  # not calibrated yet: the optics' magnification table, if any
            if optics is None:
                raise BadInputError("the pixel size is unknown (no calibration, no zoom optics in the rig "
                                    "profile): calibrate the manipulators first (Rig > Calibrate)")
            return [optics.um_per_px()] * len(shapes)
        f = self.auto.frames["N"]
        factor = 1.0 if optics is None else self.auto.zoom / optics.zoom()
        return [pixel_size_on_glass(f.matrices[k], shapes[k][:2], f.glass_z_um) * factor
                for k in range(len(shapes))]

    def analyze_views(self, images, sizes=None) -> None:
        """Live analysis: each camera's 2D analysis, the views in parallel (the compiled kernels
        release the GIL), for the overlays; the 3D decision is Detect's.  While the imaging setup
        wizard is open the counts it tunes by come too."""
        from fibrobot_core.analysis import analyze_image
        from fibrobot_core.analysis.params import VisionParams
        from fibrobot_core.analysis.preview import preview_counts
        from fibrobot_core.automation.targets import pixel_size_on_glass
        from fibrobot_gui.overlays import ViewOverlay, live_overlay

        mode = "wet" if self.auto.mode == "wet" else ("bond" if self.auto.mode == "bond" else "dry-fiber")
        from fibrobot_core.automation.targets import pixel_steps_on_glass

        sizes = self.pixel_sizes_um([im.shape for im in images]) if sizes is None else sizes
        f = None if self.auto.frames is None else self.auto.frames["N"]
        zoom_factor = 1.0 if f is None else \
            sizes[0] / pixel_size_on_glass(f.matrices[0], images[0].shape, f.glass_z_um)
        params = self.s.vision_params or VisionParams()
        counting = self.s.want_counts

        def one(k):
            image = images[k]
            stats = None
            if counting:  # the wizard's figures, also for a frame too saturated to analyse
                sample = image[::4, ::4]
                full = 255 if image.dtype == np.uint8 else 2 ** params.segmentation.sixteen_bit_depth - 1
                to_8bit = 255.0 / full
                steps = (sizes[k], sizes[k]) if f is None else \
                    pixel_steps_on_glass(f.matrices[k], image.shape, f.glass_z_um)
                stats = {"counts": None, "error": None, "um_per_px": sizes[k],
                         "um_per_px_uv": tuple(v * zoom_factor for v in steps),
                         "saturated_percent": float(np.count_nonzero(sample >= full)) / sample.size * 100.0,
                         "background_grey": float(np.median(sample)) * to_8bit,
                         "bright_grey": float(np.percentile(sample, 99.9)) * to_8bit}
            try:
                result = analyze_image(image, um_per_px=sizes[k], params=params, mode=mode)
            except FibrobotError as exc:  # e.g. a frame half saturated: said once, the counts carry it
                if stats is not None:
                    stats["error"] = str(exc)
                return None, ViewOverlay(), stats, str(exc)
            overlay = live_overlay(result)  # drawn on the UI thread, prepared here
            if stats is not None:
                stats["counts"] = preview_counts(image, result, params)
            return result, overlay, stats, None
        t = time.perf_counter()
        out = list(self.s.pool.map(one, range(len(images))))
        errors = "; ".join(f"camera {k + 1}: {e}" for k, (*_, e) in enumerate(out) if e)
        if errors and errors != self._live_error:
            self.s.error.emit(f"live analysis: {errors}")
        self._live_error = errors
        if not self.s.live_view:  # offline images are shown now: these frames' overlays would cover them
            return
        out = [o[:3] for o in out]
        self.s.live_objects.emit([r for r, _, _ in out], [o for _, o, _ in out], time.perf_counter() - t)
        if counting:
            self.s.live_counts.emit([c for _, _, c in out])

    @Slot()
    def detect_now(self) -> None:
        if self.auto is None:
            return
        images = [cam.grab().image for cam in self.auto.bench.cameras]
        self.s.show_frames(images)
        self.detect(images)

    def detect(self, images) -> None:
        from fibrobot_core.automation.targets import detect

        if self.auto.frames is None:
            self.s.error.emit(f"detection: {', '.join(self.auto.missing)} not calibrated at zoom "
                              f"{self.auto.zoom:g}: calibrate first (Rig > Calibrate)")
            return
        try:
            t = time.perf_counter()
            d = detect(images, self.auto.frames, self.auto.mode, params=self.s.vision_params)
            self.s.detection.emit(d, time.perf_counter() - t)
        except FibrobotError as exc:
            self.s.error.emit(f"detection: {exc}")

    @Slot(bool)
    def autograsp(self, new_sample: bool) -> None:
        if self.auto is None:
            return
        s = self.s
        s.busy = True
        try:
            if new_sample and self.auto.bench.simulated:  # (a real rig's is the one on the holder)
                s.seed += 1
                self.auto.new_sample(s.seed)
            self.auto.run = s.run  # the cycle's frames, events and record go to the application's run folder
            result = self.auto.cycle(s.seed, supervisor=s.supervisor if s.supervised else None,
                                     recorder=_Recorder(s, s.run), vision_params=s.vision_params)
            s.finished.emit(result)
        except FibrobotError as exc:
            s.error.emit(str(exc))
            s.refused.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 -- an unexpected fault: said, and the button ready again
            s.error.emit(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")
            s.refused.emit(f"{type(exc).__name__}: {exc}")
        finally:
            s.busy = False
            self.positions()

    def observe_motion(self, force: bool = False) -> None:
        """While a sequence moves the axes (this thread is in it): the positions at 5 Hz and at the
        start of every step, so the tips and jaws follow on the screen."""
        now = time.monotonic()
        if (force or now - getattr(self, "_observed_at", 0.0) >= 0.2) and self.auto is not None:
            self._observed_at = now
            self.s.positions.emit(self.auto.bench.rig.positions())

    def positions(self) -> None:
        rig = self.auto.bench.rig
        states = {}
        for name, ctl in rig.controllers.items():
            try:
                ctl.status(0)
                states[name] = True
            except FibrobotError:
                states[name] = False
        self.s.connections.emit(states)
        try:
            self.s.positions.emit(rig.positions())
        except FibrobotError as exc:
            self.s.error.emit(f"positions: {exc}")

    @Slot(str, float)
    def jog(self, axis: str, step: float) -> None:
        try:
            self.auto.bench.rig.axes[axis].move_by(step).wait()
        except FibrobotError as exc:
            self.s.error.emit(f"jog {axis}: {exc}")
        self.positions()

    @Slot(str, float)
    def move_to(self, axis: str, target: float) -> None:
        try:
            self.auto.bench.rig.axes[axis].move_to(target).wait()
        except FibrobotError as exc:
            self.s.error.emit(f"move {axis}: {exc}")
        self.positions()

    @Slot(str, bool)
    def gripper(self, name: str, open_: bool) -> None:
        try:
            g = self.auto.bench.rig.grippers[name]
            (g.open_to_um(self.auto.params.opening_um) if open_ else g.close()).wait()
        except (FibrobotError, KeyError) as exc:
            self.s.error.emit(f"gripper {name}: {exc}")
        self.positions()

    @Slot(dict)
    def set_imaging(self, changes: dict) -> None:
        """Exposure and gain (every camera), backlight, zoom and focus.  Reaching a zoom applies the
        imaging profile saved for it (its exposure, gain, backlight and vision parameters)."""
        if self.auto is None:
            return
        bench = self.auto.bench
        rig = bench.rig
        try:
            if "zoom" in changes and self.s.want_counts:
                raise FibrobotError("the imaging setup is open for this zoom: finish or cancel it first")
            if "zoom" in changes:
                if rig.optics is None:
                    raise FibrobotError("this rig has no motorized zoom (no [optics] in its profile)")
                rig.optics.set_zoom(float(changes["zoom"]))
                rig.optics.wait_idle(bench.clock)
                self.apply_zoom_profile()
                if abs(rig.optics.zoom() - self.auto.zoom) > 0.005:
                    self.s.error.emit(f"zoom {rig.optics.zoom():.2f}: the calibrations are for zoom "
                                      f"{self.auto.zoom:g}; sequences are refused until the zoom is back or the "
                                      "rig is calibrated at this zoom")
            if "focus_steps" in changes:
                if rig.optics is None:
                    raise FibrobotError("this rig has no motorized focus (no [optics] in its profile)")
                rig.optics.move_focus(int(changes["focus_steps"]))
                rig.optics.wait_idle(bench.clock)
            self._apply_settings(changes)
        except FibrobotError as exc:
            self.s.error.emit(f"imaging: {exc}")
        self.imaging_state()

    def _apply_settings(self, settings: dict) -> None:
        rig, cameras = self.auto.bench.rig, self.auto.bench.cameras
        if "exposure_us" in settings:
            for cam in cameras:
                cam.set_exposure_us(float(settings["exposure_us"]))
        if "gain_db" in settings:
            for cam in cameras:
                cam.set_gain_db(float(settings["gain_db"]))
        if "backlight_percent" in settings:
            rig.backlight.set_intensity_percent(float(settings["backlight_percent"]))

    def apply_zoom_profile(self) -> None:
        """The imaging profile of the optics' zoom, if one is saved: applied, and said."""
        optics = self.auto.bench.rig.optics
        store = self.s.imaging_store
        if optics is None or store is None:
            return
        zoom = optics.zoom()
        try:
            profile = store.for_zoom(zoom)
        except FibrobotError as exc:  # a broken file: said, and the settings kept
            self.s.error.emit(f"imaging profile: {exc}")
            return
        if profile is None:
            self.s.status.emit(f"zoom {zoom:.2f}: no imaging profile saved (Rig > Imaging setup); settings kept")
            return
        try:
            self._apply_settings({"exposure_us": profile.exposure_us, "gain_db": profile.gain_db,
                                  "backlight_percent": profile.backlight_percent})
        except FibrobotError as exc:
            self.s.error.emit(f"imaging profile of zoom {zoom:.2f} not applied: {exc}")
            return
        self.s.vision_params = profile.vision
        self.s.vision_applied.emit(profile.vision)
        self.s.status.emit(f"zoom {zoom:.2f}: imaging profile of {profile.saved_at or 'unknown date'} applied "
                           f"(exposure {profile.exposure_us:g} µs, gain {profile.gain_db:g} dB, backlight "
                           f"{profile.backlight_percent:g} %)")

    def imaging_state(self) -> None:
        bench = self.auto.bench
        rig, cam = bench.rig, bench.cameras[0]
        state = {"exposure_us": cam.exposure_us, "gain_db": cam.gain_db,
                 "backlight_percent": rig.backlight.intensity_percent, "calibrated_zoom": self.auto.zoom}
        try:
            if rig.optics is not None:
                state.update(zoom=rig.optics.zoom(), um_per_px=rig.optics.um_per_px(),
                             focus_steps=rig.optics.focus_steps(), zoom_range=rig.optics.zoom_range())
        except FibrobotError as exc:
            self.s.error.emit(f"optics: {exc}")
        self.s.imaging.emit(state)

    @Slot(str)
    def use_calibration(self, path: str) -> None:
        """A calibration saved by the wizard, used from the next cycle on (the views and the 3D view
        get the new mapping through ``opened``)."""
        from fibrobot_core.calibration.store import load_calibration

        s = self.s
        if self.auto is None:
            return
        try:
            from fibrobot_core.calibration.store import CalibrationStore

            cal = load_calibration(path)
            self.auto.use_calibration(cal, store=CalibrationStore(Path(path).parent))
            self.apply_zoom_profile()  # the calibration's lights and focus undone: the zoom's imaging again
            self.imaging_state()
            s.opened.emit(self.auto.frames, self.auto.image_shape)
            if s.run is not None:  # a run folder holds the calibrations all its cycles were made with:
                self.new_run()     # the next cycles go to a new one
            s.status.emit(f"calibration of {cal.manipulator} in use: {path}")
        except FibrobotError as exc:
            s.error.emit(f"the new calibration is not used: {exc}")
        self.positions()

    @Slot()
    def new_run(self) -> None:
        """The current run folder closed (all of it on disk), a new one begun."""
        s = self.s
        if self.auto is None or s.run_dir is None:
            s.error.emit("this session keeps no run folder (started without one)")
            return
        from fibrobot_core.automation.run_folder import RunFolder

        try:
            old = s.run
            new = RunFolder(Path(s.run_dir), self.auto.mode)
            new.write_setup(profile=self.auto.profile, calibrations=self.auto.calibrations,
                            params=self.auto.params, mode=self.auto.mode)
            s.run = new
            if old is not None:
                old.close()
            s.run_started.emit(str(new.folder))
            s.status.emit(f"new run folder {new.folder}" + (f" (the last one, {old.folder}, is closed)" if old else ""))
        except FibrobotError as exc:
            s.error.emit(f"new run folder: {exc}")

    @Slot(list, object)
    def analyze_files(self, paths: list, um_per_px) -> None:
        """Offline analysis: image files (one per camera view) analysed as the live view would; the
        live view stays paused while they are shown."""
        from fibrobot_core.analysis import analyze_image
        from fibrobot_core.vision.frames import read_image
        from fibrobot_gui.overlays import live_overlay

        s = self.s
        with self._latest_lock:
            self._latest = None  # frames waiting for the live analysis: not drawn over these
        try:
            cameras = len(self.auto.bench.cameras)
            if not paths or len(paths) > cameras:
                raise FibrobotError(f"choose one image per camera view, 1 to {cameras}; got {len(paths)}")
            images = [read_image(p) for p in paths]
            own = self.pixel_sizes_um([self.auto.image_shape] * len(images))
            sizes = []
            for k, im in enumerate(images):
                if um_per_px is not None:
                    sizes.append(float(um_per_px))
                elif im.shape[:2] == tuple(self.auto.image_shape):
                    sizes.append(own[k])  # a frame of this camera: its calibration's scale
                else:
                    raise FibrobotError(f"{paths[k]}: {im.shape[1]} x {im.shape[0]} px is not this camera's "
                                        "frame size: give its µm per pixel")
            mode = "wet" if self.auto.mode == "wet" else ("bond" if self.auto.mode == "bond" else "dry-fiber")
            t = time.perf_counter()
            results = list(s.pool.map(lambda k: analyze_image(images[k], um_per_px=sizes[k], params=s.vision_params,
                                                              mode=mode), range(len(images))))
            overlays = [live_overlay(r) for r in results]
            s.offline.emit([str(p) for p in paths], images, results, overlays, time.perf_counter() - t)
        except FibrobotError as exc:
            s.error.emit(f"offline analysis: {exc}")

    @Slot(str)
    def set_mode(self, mode: str) -> None:
        """Dry fiber <-> bond on Fibrobot II: a missing calibration made first on the simulated rig
        (unpaced: nobody watches a calibration grid), a fresh sample of the mode's kind, and a new run
        folder (a run holds one mode)."""
        s = self.s
        if self.auto is None or s.busy:
            return
        clock = self.auto.bench.clock
        paced = getattr(clock, "paced", False)
        try:
            s.status.emit(f"switching to the {mode} mode…")
            if paced:
                clock.unpace()
            had = set(self.auto.calibrations)
            try:
                self.auto.set_mode(mode)
            finally:
                if paced:
                    clock.pace()
            s.mode = mode
            if self.auto.bench.simulated:
                s.seed += 1
                self.auto.new_sample(s.seed)
            if s.calibration is None:
                self.keep_calibrations([c for n, c in self.auto.calibrations.items() if n not in had])
            s.opened.emit(self.auto.frames, self.auto.image_shape)
            s.mode_changed.emit(mode)
            if s.run is not None:
                self.new_run()
            s.status.emit(f"mode {mode}" + (f"; {', '.join(self.auto.missing)} not calibrated"
                                            if self.auto.missing else ""))
        except FibrobotError as exc:
            s.error.emit(f"mode not changed: {exc}" if self.auto.mode != mode else f"mode {mode}: {exc}")
            s.mode = self.auto.mode  # whatever the rig is in now
            s.mode_changed.emit(self.auto.mode)
        self.positions()

    @Slot()
    def reconnect(self) -> None:
        if self.auto is None:  # the rig did not open (e.g. a controller unplugged): try again
            self.s.start()
            return
        try:
            for line in self.auto.recover():
                self.s.status.emit(f"reconnect: {line}")
        except FibrobotError as exc:
            self.s.error.emit(f"reconnect: {exc}")
        self.positions()

    @Slot()
    def close(self) -> None:
        if self.timer is not None:
            self.timer.stop()
            self.timer = None  # released here, on the thread it belongs to
        if self._analysis is not None:  # the rig is let go of only when no analysis reads it
            try:
                self._analysis.result(timeout=30)
            except Exception:  # noqa: BLE001 -- already said by _analyze_safely
                pass
        if self.auto is not None:
            self.auto.close()
            self.auto = None
        if self.s.run is not None:
            self.s.run.close()
            self.s.run = None


class RigSession(QObject):
    opened = Signal(object, object)  # RigFrames, image shape
    frames = Signal(list, object)  # one image per camera reduced for the screen; {"shape": full (h, w), "t_grab": delivered}
    detection = Signal(object, float)  # Detection, seconds
    live_objects = Signal(list, list, float)  # each camera's AnalysisResult (2D), its ViewOverlay, seconds
    finished = Signal(object)  # CycleResult
    target = Signal(object)  # a cycle's chosen Candidate (again after the stage's turn)
    offline = Signal(list, list, list, list, float)  # paths, images, AnalysisResults, ViewOverlays, seconds
    run_started = Signal(str)  # a new run folder
    refused = Signal(str)  # an auto-grasp that could not start (why)
    positions = Signal(dict)
    connections = Signal(dict)  # controller -> connected
    event = Signal(dict)
    step = Signal(str, int, int)
    proposal = Signal(object)  # supervised mode: a Proposal waiting for accept / reject / override
    status = Signal(str)
    error = Signal(str)
    live_counts = Signal(list)  # per camera (imaging setup): counts, um_per_px, saturated_percent, grey levels
    imaging = Signal(dict)  # zoom, um_per_px, focus_steps, exposure_us, gain_db, backlight_percent, ...
    mode_changed = Signal(str)  # the mode in use (after a switch, or the one kept when it was refused)
    vision_applied = Signal(object)  # VisionParams an imaging profile brought

    _open = Signal(str, object)
    _detect = Signal()
    _autograsp = Signal(bool)
    _jog = Signal(str, float)
    _move_to = Signal(str, float)
    _gripper = Signal(str, bool)
    _reconnect = Signal()
    _set_mode = Signal(str)
    _imaging = Signal(dict)
    _new_run = Signal()
    _use_calibration = Signal(str)
    _analyze_files = Signal(list, object)
    _close = Signal()

    def __init__(self, *, mode: str = "dry-fiber", calibration=None, store_folder: Path | None = None,
                 seed: int = 0, live_hz: float = 10.0, calibration_settings=None, run_dir: Path | None = Path("runs"),
                 imaging_folder: Path | None = None, fast_sim: bool = False, profile=None):
        super().__init__()
        self.profile = profile  # a rig profile (path or RigProfile); None: the mode's simulated rig
        # the simulated rig is prepared (a first start's calibration: minutes of simulated motion) on
        # its virtual clock, then paced: motion takes as long as on a rig, as an operator watches it;
        # fast_sim keeps it unpaced (as fast as the computation goes: the tests)
        self.fast_sim = fast_sim
        from fibrobot_core.automation.imaging_profile import ImagingProfileStore

        # imaging profiles per zoom (None: none are applied or saved)
        self.imaging_store = ImagingProfileStore(imaging_folder) if imaging_folder is not None else None
        self.run_dir = run_dir  # None: no run folder (and no record)
        self.mode, self.calibration, self.store_folder = mode, calibration, store_folder
        self.seed, self.live_hz, self.calibration_settings = seed, live_hz, calibration_settings
        self.control = SequenceControl()
        self.events = SequenceEvents()
        self.events.step.connect(lambda n, i, t: self.step.emit(n, i, t))
        self.live_analysis = False
        self.live_view = True  # False: the views hold what was put there (offline images)
        self.want_counts = False  # the imaging setup wizard's counts with each live analysis
        self.vision_params = None  # the core's defaults until the operator applies others
        self.supervised = False
        from fibrobot_core.automation.override import QueueSupervisor

        self.supervisor = QueueSupervisor(self.control)  # answered from the UI thread (submit)
        self.events.proposal.connect(lambda p: self.proposal.emit(p))
        self.events.detected.connect(lambda d: self.detection.emit(d, 0.0))  # what the cycle saw, drawn
        self.events.target.connect(lambda c: self.target.emit(c))
        self.run = None
        self.busy = False
        from concurrent.futures import ThreadPoolExecutor

        self.pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="fibrobot-analysis",
                                       initializer=yield_to_the_ui_thread)
        self.dispatch = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fibrobot-live",
                                           initializer=yield_to_the_ui_thread)
        self.display_px = (1226, 1028)  # (w, h) device pixels of the largest camera view, set by the window
        self.thread = QThread()
        self.thread.setObjectName("fibrobot-rig")
        self.worker = Worker(self)
        self.worker.moveToThread(self.thread)
        self.control.observer = self.worker.observe_motion
        self.events.step.connect(lambda *_: self._positions_at_step())  # in the cycle, on the worker thread
        self._open.connect(self.worker.open)
        self._detect.connect(self.worker.detect_now)
        self._autograsp.connect(self.worker.autograsp)
        self._jog.connect(self.worker.jog)
        self._move_to.connect(self.worker.move_to)
        self._gripper.connect(self.worker.gripper)
        self._reconnect.connect(self.worker.reconnect)
        self._set_mode.connect(self.worker.set_mode)
        self._imaging.connect(self.worker.set_imaging)
        self._new_run.connect(self.worker.new_run)
        self._use_calibration.connect(self.worker.use_calibration)
        self._analyze_files.connect(self.worker.analyze_files)
        # closing waits for the worker to let go of the rig (an abort first ends any cycle)
        self._close.connect(self.worker.close, Qt.ConnectionType.BlockingQueuedConnection)
        self.thread.start()

    def _positions_at_step(self) -> None:
        try:
            self.worker.observe_motion(force=True)
        except FibrobotError:
            pass  # the cycle meets a lost device itself, and says so

    def start(self) -> None:
        calibration = self.calibration
        if calibration is None and self.store_folder is not None and Path(self.store_folder).is_dir() \
                and any(Path(self.store_folder).glob("*.json")):
            calibration = self.store_folder
        self._open.emit(self.mode, calibration)

    def show_frames(self, images, t_grab: float | None = None) -> None:
        """Called on the worker thread: the frames reduced (area-averaged) to about the size the views
        show them at, so the UI thread draws a few hundred thousand pixels, not ten million (the views
        keep full-frame pixel coordinates)."""
        import cv2

        out = []
        for im in images:
            h, w = im.shape[:2]
            dw, dh = self.display_px
            f = min(1.0, max(0.1, min(dw / w, dh / h)))
            if f < 0.999:
                im = cv2.resize(im, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
            out.append(np.ascontiguousarray(im))
        self.frames.emit(out, {"shape": images[0].shape[:2], "t_grab": time.monotonic() if t_grab is None else t_grab})

    def detect(self) -> None:
        self._detect.emit()

    def autograsp(self, new_sample: bool = True) -> None:
        self._autograsp.emit(new_sample)

    def jog(self, axis: str, step: float) -> None:
        self._jog.emit(axis, step)

    def move_to(self, axis: str, target: float) -> None:
        self._move_to.emit(axis, target)

    def gripper(self, name: str, open_: bool) -> None:
        self._gripper.emit(name, open_)

    def reconnect(self) -> None:
        self._reconnect.emit()

    def set_mode(self, mode: str) -> None:
        self._set_mode.emit(mode)

    def new_run(self) -> None:
        self._new_run.emit()

    def use_calibration(self, path) -> None:
        self._use_calibration.emit(str(path))

    def analyze_files(self, paths, um_per_px: float | None = None) -> None:
        """Offline analysis of image files; the live view pauses while they are shown."""
        self.live_view = False
        self._analyze_files.emit([str(p) for p in paths], um_per_px)

    def set_imaging(self, changes: dict | None = None, **more) -> None:
        """zoom, focus_steps, exposure_us, gain_db, backlight_percent: set on the worker thread."""
        self._imaging.emit({**(changes or {}), **more})

    def stop_all(self) -> list[str]:
        """From the UI thread, at once: stop every axis, abort the sequence."""
        self.control.abort("Stop all pressed")
        auto = self.worker.auto
        if auto is None:
            return []
        return auto.bench.rig.stop_all()

    def submit(self, decision) -> None:
        """The operator's answer to the waiting proposal."""
        self.supervisor.submit(decision)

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
