"""The operator's main window: both camera views, the 3D view, the control
panel, device positions, results and the log, in docks (layout remembered).

Its docks and their layout are :mod:`fibrobot_gui.window_layout`, its menus
:mod:`fibrobot_gui.window_menus`, the File menu's work
:mod:`fibrobot_gui.window_files`; this module connects the session's signals
to what the window shows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QMainWindow

from fibrobot_core.automation.run_params import RunParams, params_hash
from fibrobot_core.automation.targets import pixel_size_on_glass, project_to_view
from fibrobot_core.errors import FibrobotError
from fibrobot_core.station.data_dir import DataDir
from fibrobot_core.station.grasp_session import SessionGoal
from fibrobot_core.stereo.epipolar import fundamental_matrix
from fibrobot_core.vision.frames import read_image
from fibrobot_gui import window_layout, window_menus
from fibrobot_gui.keyboard_jog import KeyboardJog
from fibrobot_gui.log_sentences import cycle_summary, sentence
from fibrobot_gui.overlays import centerlines_of
from fibrobot_gui.palette import rgb
from fibrobot_gui.screen_state import ScreenState
from fibrobot_gui.session import RigSession
from fibrobot_gui.widgets.busy_indicator import BusyIndicator
from fibrobot_gui.widgets.control_panel import ControlPanel
from fibrobot_gui.widgets.devices_panel import DevicesPanel
from fibrobot_gui.widgets.force_histograms import HistogramsTab
from fibrobot_gui.widgets.force_test_panel import ForceTestPanel
from fibrobot_gui.widgets.log_panel import LogPanel
from fibrobot_gui.widgets.override_panel import OverridePanel
from fibrobot_gui.widgets.parameters_panel import ParametersPanel
from fibrobot_gui.widgets.reference_dialog import confirm_referencing, confirm_touch_down
from fibrobot_gui.widgets.results_panel import MAX_ROWS, ResultsPanel
from fibrobot_gui.widgets.scene3d_geometry import jaw_poses
from fibrobot_gui.widgets.skip_list_panel import SkipListPanel
from fibrobot_gui.widgets.view3d import View3D
from fibrobot_gui.window_files import FileActions

DEFAULT_SIZE = window_layout.DEFAULT_SIZE
SKELETON_COLOURS = {"fiber": rgb("graspable"), "bond": rgb("bond")}  # Detect's and the cycles' candidates


class MainWindow(FileActions, QMainWindow):
    def __init__(self, session: RigSession, *, remember_layout: bool = True):
        super().__init__()
        self.session = session
        self.setWindowTitle("Fibrobot — simulated rig")
        self.resize(*DEFAULT_SIZE)
        self.rig_frames = None
        self.frame_latencies_s: list[float] = []
        self.run_rows: list = []  # (cycle number, CycleResult) of this session's run, the newest MAX_ROWS
        self.cycles_done = 0  # in this run folder
        self.controls = ControlPanel(session.mode)
        self.override = OverridePanel()
        self.view3d = View3D()
        self.devices = DevicesPanel()
        self.positions = self.devices.table
        self.results_panel = ResultsPanel()
        self.table = self.results_panel  # (the results table)
        self.histograms = HistogramsTab(self.results_panel.histograms)  # the fibers', or a kind of force test's
        self.skipped = SkipListPanel()  # the skip list: a tab beside the results table
        self.force_tests = ForceTestPanel()  # force tests: a tab beside the results table
        self.force_tests.suit_mode(session.mode)
        self.shown_run = None  # an opened run folder shown in the table (None: this session's run)
        data = session.options.get("data") or DataDir.default()  # (the station's: the lab's presets are there)
        self.parameters = ParametersPanel(RunParams, presets_dir=data.presets)
        self.parameters.applied.connect(self._vision_applied_here)
        self.log_panel = LogPanel()
        self.log, self.log_level, self.log_filter = self.log_panel.text, self.log_panel.level, self.log_panel.filter
        window_layout.build(self)
        self.results_dock = self.docks["results"]
        self.busy = BusyIndicator()
        self.statusBar().addPermanentWidget(self.busy)
        session.working.connect(self.busy.working)
        self.opening = True  # until the rig is open: the control panel says what the start is doing
        self.controls.step_label.setText("opening the rig…")
        self.statusBar().showMessage("starting…")
        window_menus.build(self)
        self.settings = QSettings("Fibrobot", "operator") if remember_layout else None
        if self.settings is not None and self.settings.value("geometry") is not None:
            self.restoreGeometry(self.settings.value("geometry"))
            self.restoreState(self.settings.value("state"), window_layout.LAYOUT_VERSION)
        self.screen_state = ScreenState(self)  # connected first (its slots run first); Esc = STOP ALL everywhere
        c = self.controls
        c.detect.connect(session.detect)
        c.autograsp.connect(self._autograsp)
        c.stop_all.connect(self._stop_all)
        c.abort.connect(session.abort)
        c.pause.connect(session.pause)
        c.live.connect(lambda on: setattr(session, "live_analysis", on))
        c.supervised.connect(lambda on: setattr(session, "supervised", on))
        c.mode.activated.connect(self._choose_mode)  # the operator's choice only (not setCurrentText)
        session.stopped.connect(self._stopped)
        session.resumed.connect(self._resumed)
        session.mode_changed.connect(self._mode_changed)
        session.proposal.connect(self._proposal)
        self.override.points_changed.connect(self._proposal_points)
        self.override.decided.connect(self._decided)
        for v in self.views:
            v.dragged.connect(self.override.drop)
            v.cursor.connect(self._cursor)
            v.clicked.connect(self._annotation_click)
        self.annotation = None  # the annotation tool, once opened (File > Annotate grasp points)
        self.offline_paths: list = []  # the offline images the views show (empty: the live view)
        session.opened.connect(self._opened)
        session.open_failed.connect(self._open_failed)
        session.frames.connect(self._frames)
        session.detection.connect(self._detection)
        session.live_objects.connect(self._live_objects)
        session.step.connect(c.on_step)
        session.session_state.connect(c.session_state)
        session.session_progress.connect(c.session_progress)
        session.skips.connect(self.skipped.show_entries)
        self.skipped.clear.connect(session.clear_skips)
        self.skipped.count_changed.connect(self._skipped_count)
        session.finished.connect(self._finished)
        self.force_tests.start.connect(session.force_test)
        self.force_tests.abort.connect(session.abort)
        session.test_samples.connect(self.force_tests.add_samples)
        session.test_done.connect(self.force_tests.add_result)
        session.test_done.connect(self.histograms.add_test)
        self.force_tests.exclude.connect(session.exclude_test)
        self.force_tests.check_sensors.connect(session.check_sensors)
        session.sensor_checked.connect(self.force_tests.checked)
        session.test_excluded.connect(self.force_tests.excluded)
        session.test_excluded.connect(self.histograms.excluded)
        session.mode_changed.connect(self.force_tests.suit_mode)
        session.refused.connect(c.cycle_refused)
        session.target.connect(self._target)
        session.offline.connect(self._offline)
        session.run_started.connect(self._run_started)
        session.positions.connect(self.devices.set_positions)
        session.positions.connect(self._tips)
        session.connections.connect(self.devices.set_connections)
        session.frame_counts.connect(self.devices.set_frame_counts)
        self.devices.jog.connect(session.jog)
        self.keyboard_jog = KeyboardJog(self, self.devices)
        self.devices.move_to.connect(session.move_to)
        self.devices.gripper.connect(session.gripper)
        self.devices.reconnect.connect(session.reconnect)
        self.devices.imaging.connect(session.set_imaging)
        session.imaging.connect(self.devices.set_imaging)
        session.vision_applied.connect(self.parameters.show_params)
        session.status.connect(self._status)
        session.error.connect(self._error)
        session.event.connect(self._event)  # a method: delivered on the UI thread (a lambda would run on the worker)

    def reference(self, controller: str | None = None, *, confirm: bool = True) -> bool:
        """Rig > Reference: every axis (or ``controller``'s) finds its reference mark, after the operator
        has read what will move; returns whether it was started."""
        state = self.session.state
        if state is None:
            self._error("the rig is not open yet")
            return False
        axes = None if controller is None else list(dict(state.controllers)[controller])
        if confirm and not confirm_referencing(self, controller, axes):
            self._log("referencing not started")
            return False
        self.session.reference(axes)
        return True

    def autofocus(self) -> None:
        """Rig > Autofocus: a focus sweep at the zoom in use; the in-focus position kept in its imaging profile."""
        if self.session.state is None:
            self._error("the rig is not open yet")
            return
        self.session.on_station("autofocus", failed="autofocus")

    def touch_down(self, *, confirm: bool = True) -> bool:
        """Rig > Touch down: each calibrated jaw lowered slowly onto the glass, after the operator agreed."""
        if self.session.state is None:
            self._error("the rig is not open yet")
            return False
        if confirm and not confirm_touch_down(self):
            self._log("touch-down not started")
            return False
        self.session.on_station("touch_down", failed="touch-down")
        return True

    def _fill_reference_menu(self, state) -> None:
        menu = self.reference_menu
        menu.clear()
        for name, axes in state.controllers:
            menu.addAction(f"{name} ({', '.join(axes)})…", lambda name=name: self.reference(name))

    def calibrate(self):
        from fibrobot_gui.widgets.calibration_wizard import CalibrationWizard

        if self.session.state is None:
            self._error("the rig is not open yet")
            return None
        if getattr(self, "wizard", None) is not None and self.wizard.isVisible():
            self.wizard.raise_()  # one calibration at a time
            return self.wizard
        folder = self.session.state.calibration_store
        state = getattr(self.devices, "state", {})  # the optics as last read (no zoom: none motorized)
        self.wizard = CalibrationWizard(self.session, folder, self, view3d=self.view3d, frames=self.rig_frames,
                                        zoom_now=state.get("zoom"), zoom_range=state.get("zoom_range"))
        self.wizard.finished.connect(self._calibration_done)
        self.wizard.show()
        return self.wizard

    def _calibration_done(self, _code: int) -> None:
        saved = self.wizard.saved_to
        self.screen_state.new_view("the calibration wizard closed")
        self._log(f"Calibration saved to {saved}." if saved else "Calibration not saved.")
        if saved:
            self._say_new_run_folder("Using the new calibration")
            self.session.use_calibration(saved)  # from the next cycle on

    def imaging_setup(self):
        from fibrobot_gui.widgets.imaging_wizard import ImagingWizard

        if self.session.state is None:
            self._error("the rig is not open yet")
            return None
        if getattr(self, "imaging_wizard", None) is not None and self.imaging_wizard.isVisible():
            self.imaging_wizard.raise_()  # one imaging setup at a time
            return self.imaging_wizard
        self._live_box_before = self.controls.live_box.isChecked()
        self.controls.live_box.setChecked(True)  # the preview is the live analysis, shown as such
        self.imaging_wizard = ImagingWizard(self.session, self)
        self.imaging_wizard.finished.connect(self._imaging_done)
        # beside the camera views it previews on, not over them: at the window's left, over the devices
        top_left = self.mapToGlobal(self.rect().topLeft())
        self.imaging_wizard.resize(min(480, self.width() // 3), min(640, self.height() - 80))
        self.imaging_wizard.move(top_left.x(), top_left.y() + 60)
        self.imaging_wizard.show()
        return self.imaging_wizard

    def _imaging_done(self, _code: int) -> None:
        w = self.imaging_wizard
        self.controls.live_box.setChecked(self._live_box_before)
        self.screen_state.new_view("the imaging setup closed", scene3d=False)  # its trial overlays go
        self._log(f"imaging profile saved to {w.saved_to}" if w.saved_to
                  else "imaging setup cancelled: settings put back")

    def _live_view(self, on: bool) -> None:
        self.session.live_view = on
        if on:
            self.offline_paths = []
            if self.annotation is not None:
                self.annotation.set_images([])
            self._draw_annotations()
        self._log("live view on" if on else "live view paused")

    def open_images(self, paths=None, um_per_px: float | None = None) -> None:
        """Image files analysed offline, one per camera view; the live view pauses while they are shown."""
        if paths is None:
            from PySide6.QtWidgets import QFileDialog, QInputDialog

            paths, _ = QFileDialog.getOpenFileNames(self, "Open images (one per camera view)", "",
                                                    "Images (*.tif *.tiff *.png *.jpg *.jpeg *.bmp)")
            if not paths:
                return
            shape = getattr(self, "image_shape", None)
            try:
                foreign = shape is not None and read_image(paths[0]).shape[:2] != tuple(shape)
            except FibrobotError as exc:
                self._error(str(exc))
                return
            if foreign:
                um_per_px, ok = QInputDialog.getDouble(self, "Pixel size", "µm per pixel of these images:", 2.0,
                                                       0.01, 1000.0, 3)
                if not ok:
                    return
        self.live_action.blockSignals(True)
        self.live_action.setChecked(False)
        self.live_action.blockSignals(False)
        self.session.analyze_files(list(paths), um_per_px)

    def annotate(self):
        """The annotation tool on the offline images shown: the operator's own grasp points, saved as the
        ``fibrobot evaluate`` CSV.  Refused (said) while the views show the live cameras."""
        if self.session.live_view or not self.offline_paths:
            self._error("annotation marks offline images: open them first (File > Open images for offline "
                        "analysis), then File > Annotate grasp points")
            return None
        if self.annotation is None:
            from fibrobot_gui.widgets.annotation_dialog import AnnotationDialog

            self.annotation = AnnotationDialog(self)
            self.annotation.changed.connect(self._draw_annotations)
            self.annotation.finished.connect(lambda _code: self._annotating(False))
        self.annotation.set_images(self.offline_paths)
        self._annotating(True)
        self.annotation.show()
        return self.annotation

    def _annotating(self, on: bool) -> None:
        for v in self.views:
            v.annotating = on
        self._draw_annotations()

    def _annotation_click(self, view: int, u: float, v: float) -> None:
        if self.annotation is not None and self.annotation.isVisible():
            self.annotation.click(view, u, v)

    def _draw_annotations(self) -> None:
        a = self.annotation
        for k, v in enumerate(self.views):
            shown = a is not None and a.isVisible() and not self.session.live_view and k < len(self.offline_paths)
            if shown:
                v.set_annotations(*a.points_on(Path(self.offline_paths[k]).name))
            else:
                v.set_annotations([], [])

    def _offline(self, paths: list, images: list, results: list, overlays: list, seconds: float) -> None:
        import cv2

        self.offline_paths = list(paths)
        if self.annotation is not None:
            self.annotation.set_images(self.offline_paths)

        for v in self.views:
            v.clear_overlays()  # nothing left of the live analysis, Detect or a cycle
        for v, image, ov in zip(self.views, images, overlays):
            h, w = image.shape[:2]
            f = min(1.0, 1400.0 / max(h, w))
            shown = image if f >= 1.0 else cv2.resize(image, (round(w * f), round(h * f)), interpolation=cv2.INTER_AREA)
            if shown.dtype != np.uint8:
                shown = (shown / max(1, int(shown.max())) * 255).astype(np.uint8)
            v.set_frame(np.ascontiguousarray(shown), (h, w))
            v.plot.setRange(xRange=(0, w), yRange=(0, h), padding=0.02)
            v.set_live(ov)
        for path, r in zip(paths, results):
            kinds = [o.object_class for o in r.objects]
            self._log(f"offline {path}: {len(kinds)} objects ({kinds.count('fiber')} fibers, {kinds.count('bond')} "
                      f"bonds) at {r.um_per_px:.3f} µm/px in {1000 * seconds:.0f} ms")
        self.statusBar().showMessage(f"offline analysis of {len(paths)} image(s); View > Live view to go back")

    def _event(self, d: dict) -> None:
        said = sentence(d)  # the station's event document as a sentence
        if said is not None:
            self._log(said[1], said[0])
        if d.get("event") == "grasp points" and self.rig_frames is not None and d.get("tips_um"):
            for k, v in enumerate(self.views):  # where the jaws will close, in each gripper's own calibration
                v.set_grasp_points({g: project_to_view(self.rig_frames, g, tip, k)[0]
                                    for g, tip in d["tips_um"].items() if g in self.rig_frames})

    def default_layout(self) -> None:
        """View > Default layout: every dock back where it starts, at its default size."""
        for d in self.docks.values():
            d.setFloating(False)
            d.show()
        window_layout.default_sizes(self)

    def _vision_applied_here(self, params) -> None:
        self.session.vision_params = params
        self._log(f"Parameters applied (hash {params_hash(params)}): the next cycle runs with them.")

    # -- session -> window ----------------------------------------------------
    def _open_failed(self, why: str) -> None:
        self.controls.step_label.setText("the rig did not open: Devices > Reconnect tries again")
        self.controls.step_label.setToolTip(why)

    def _opened(self, state) -> None:
        if self.opening:
            self.opening = False
            self.parameters.show_params(self.session.vision_params)  # the station's tree (--preset, --params)
            self.controls.step_label.setText("idle")
            self.controls.step_label.setToolTip("")
        frames, image_shape = state.frames, state.image_shape
        self.image_shape = tuple(image_shape)
        self.view3d.set_rig(frames, image_shape)  # the display map, camera presets and sample holder
        self.rig_frames = frames
        for k, v in enumerate(self.views):
            v.frames = frames
            if frames is not None:
                v.set_pixel_size(pixel_size_on_glass(frames["N"].matrices[k], image_shape, frames["N"].glass_z_um))
        self.view3d.warm_up()
        missing = state.missing
        self._fill_reference_menu(state)
        self.devices.set_unreferenced(state.unreferenced)
        why = ""
        if state.unreferenced:
            why = f"{len(state.unreferenced)} axes not referenced: Rig > Reference all axes first"
        elif frames is None:
            why = f"{', '.join(missing)} not calibrated: Rig > Calibrate first"
        self.controls.set_ready(not why, why=why)
        self.controls.live_box.setEnabled(True)  # (without a calibration: at the optics' pixel size)

    def _frames(self, images: list, meta: dict) -> None:
        import time

        for v, image in zip(self.views, images):
            v.set_frame(image, meta["shape"])
        self.frame_latencies_s.append(time.monotonic() - meta["t_grab"])  # delivered to drawn (benchmark)
        del self.frame_latencies_s[:-500]
        sizes = [v.display_size_px() for v in self.views]
        self.session.display_px = (max(w for w, _ in sizes), max(h for _, h in sizes))

    def _target(self, candidate) -> None:
        """A cycle's target, as the cycle sees it now: the views and the 3D view show it alone."""
        from types import SimpleNamespace

        self._scene_key = None
        self._detection(SimpleNamespace(candidates=[candidate], objects=1), 0.0, status=False)

    def _detection(self, detection, seconds: float, status: bool = True) -> None:
        if self.rig_frames is None:
            return
        for k, v in enumerate(self.views):
            skeletons, points = [], {}
            for c in detection.candidates:
                skeletons.append((project_to_view(self.rig_frames, "N", c.centerline_um, k), SKELETON_COLOURS["fiber"]))
                if c.secondary_um is not None:
                    skeletons.append((project_to_view(self.rig_frames, "N", c.secondary_um, k),
                                      SKELETON_COLOURS["bond"]))
            if detection.candidates:
                first = detection.candidates[0]
                names = ("N", "S", "W")
                for g, p in zip(names, first.points_um):
                    points[g] = project_to_view(self.rig_frames, "N", p, k)[0]
            v.set_overlay(skeletons, points)
        first = detection.candidates[0] if detection.candidates else None
        # the 3D scene is rebuilt when the targets change (not for every live analysis of the same
        # sample: rendering, in software without a GPU, would hold up the UI thread)
        key = tuple((c.entry["id"], round(float(c.length_um))) for c in detection.candidates)
        in_cycle = status and seconds == 0.0  # a cycle's detection: its chosen target follows at once
        if key != getattr(self, "_scene_key", None) and not in_cycle:
            self._scene_key = key
            self.view3d.show_scene(centerlines_of(detection),
                                   None if first is None else dict(zip(("N", "S", "W"), first.points_um)),
                                   self.rig_frames["N"].glass_z_um)
        if status:
            took = f" ({1000 * seconds:.0f} ms)" if seconds > 0 else " (the cycle's detection)"
            self.statusBar().showMessage(f"{detection.objects} objects, {len(detection.candidates)} graspable{took}")

    def _tips(self, positions: dict) -> None:
        """Each calibrated gripper's jaw tip, from its live position, drawn in every view; its jaws in the
        3D view (moved, not rebuilt; re-drawn at most at 2 Hz)."""
        if self.rig_frames is None:
            return
        poses = jaw_poses(self.rig_frames, positions)
        tips = {g: pose.tip_um for g, pose in poses.items()}
        self.tip_points_um = tips
        for k, v in enumerate(self.views):
            v.show_tips({g: project_to_view(self.rig_frames, "N", p, k)[0] for g, p in tips.items()})
        self.view3d.show_jaws(poses)

    def _live_objects(self, results: list, overlays: list, seconds: float) -> None:
        """Each view's live 2D analysis, its overlay prepared on the worker thread."""
        if not self.session.live_view or self.screen_state.in_cycle:  # offline images, or the cycle's frames, shown
            return
        for v, ov in zip(self.views, overlays):
            v.set_live(ov)
        self.live_rate = 1.0 / max(seconds, 1e-3)

    def _cursor(self, index: int, u: float, v: float) -> None:
        """The cursor's epipolar line in the other view (two cameras, calibrated)."""
        if self.rig_frames is None or len(self.views) < 2:
            return
        P = self.rig_frames["N"].matrices
        other = 1 - index
        F = fundamental_matrix(P[index], P[other])
        self.views[other].show_epipolar_line(F @ np.array([u, v, 1.0]))

    def _proposal(self, proposal) -> None:
        c = proposal.candidate  # the proposed fiber first: drawing the points shows it in the 3D view
        self._proposed = [(c.centerline_um, c.width_um, c.kind)] + (
            [] if c.secondary_um is None else [(c.secondary_um, c.width_um, "bond")])
        self.override.show_proposal(proposal, self.rig_frames)
        self.statusBar().showMessage("supervised: accept, reject or drag the grasp points")

    def _proposal_points(self, uv: dict, forced: set) -> None:
        for k, v in enumerate(self.views):
            v.show_proposal({g: pts[k] for g, pts in uv.items()}, forced)
        if self.override.session is not None:
            self.view3d.show_scene(getattr(self, "_proposed", []), dict(self.override.session.points),
                                   self.rig_frames["N"].glass_z_um)

    def _decided(self, decision) -> None:
        for v in self.views:
            v.clear_proposal()
        self.session.submit(decision)  # (the cycle's decision event says it in the log)

    def _choose_mode(self, _index: int) -> None:
        mode = self.controls.mode.currentText()
        if mode != self.session.mode:
            self.controls.set_ready(False)  # until the rig is ready in the new mode
            self._log(f"Switching to the {mode} mode.")
            self._say_new_run_folder(f"The {mode} mode")
            self.session.set_mode(mode)

    def _mode_changed(self, mode: str) -> None:
        self.controls.mode.setCurrentText(mode)
        self.controls.mode.setEnabled(True)
        if self.rig_frames is not None:
            self.controls.set_ready(True)

    def _autograsp(self) -> None:
        self.controls.cycle_started()
        self.session.autograsp(True, goal=SessionGoal.of(*self.controls.goal()))

    def _skipped_count(self, n: int) -> None:
        tabs = self.results_tabs
        tabs.setTabText(tabs.indexOf(self.skipped), f"Skipped ({n})" if n else "Skipped")

    def _finished(self, result) -> None:
        self.controls.cycle_finished(result)
        self.cycles_done += 1
        self.run_rows.append((self.cycles_done, result))
        del self.run_rows[:-MAX_ROWS]  # (the run folder has them all)
        if self.shown_run is not None:  # an opened run was shown: back to this run's results
            self.shown_run = None
            self.results_dock.setWindowTitle("Results")
            self.results_panel.show_rows(self.run_rows)
            self.histograms.show_run(None)  # this session's tests
        else:
            self.results_panel.add(self.cycles_done, result)
        level, text = cycle_summary(self.cycles_done, result)
        self._log(text, level)

    def _say_new_run_folder(self, what: str) -> None:
        """Before the run folder changes (a mode switch, a new calibration): said in the log and the
        status bar, with where this run's cycles stay."""
        n = self.cycles_done
        state = self.session.state
        where = f" in {state.run_folder}" if state is not None and state.run_folder else ""
        cycles = f"{n} cycle stays" if n == 1 else f"{n} cycles stay"
        text = (f"{what} starts a new run folder: this run's {cycles}{where} and the results table starts "
                "empty (File > Open run folder shows them again).")
        self._log(text)
        self.statusBar().showMessage(text)

    def _run_started(self, folder: str) -> None:
        self.run_rows.clear()
        self.cycles_done = 0
        self.shown_run = None
        self.results_dock.setWindowTitle("Results")
        self.results_panel.show_rows([])
        self.histograms.show_run(None)  # (this session's tests stay, as the Tests tab lists them)

    def _stop_all(self) -> None:
        problems = self.session.stop_all()
        self._log("STOP ALL: every axis stopped" + (f"; problems: {'; '.join(problems)}" if problems else ""))
        self.statusBar().showMessage("all axes stopped: nothing moves until you press Resume")

    def _stopped(self, why: str, _problems: list) -> None:
        self.controls.stopped(why)

    def _resumed(self) -> None:
        self.controls.resumed()
        self._log("resumed after the stop: the rig may move again")

    def _status(self, text: str) -> None:
        self.statusBar().showMessage(text)
        if self.opening:  # preparing the analysis, calibrating the simulated rig: said, not "idle"
            self.controls.step_label.setText(text)
            self.controls.step_label.setToolTip(text)
        self._log(text)

    def _error(self, text: str) -> None:
        self.statusBar().showMessage("error: " + text.splitlines()[0])
        self._log(text, "error")

    def _log(self, text: str, level: str = "info") -> None:
        """A sentence in the operator's log at ``level`` (info, warning or error)."""
        self.log_panel.add(text, level)

    def closeEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        if self.settings is not None:
            self.settings.setValue("geometry", self.saveGeometry())
            self.settings.setValue("state", self.saveState(window_layout.LAYOUT_VERSION))
        for wizard in (getattr(self, "wizard", None), getattr(self, "imaging_wizard", None)):
            if wizard is not None and wizard.isVisible():
                # a calibration run stops at its next point (an unsaved one is dropped: the operator
                # closed the application); the imaging settings are put back
                (getattr(wizard, "discard", None) or wizard.reject)()
        self.keyboard_jog.remove()
        self.session.shutdown()
        super().closeEvent(event)


def overlay_total(window: MainWindow) -> int:
    return int(np.sum([v.overlay_counts()[0] for v in window.views]))
