"""What the window shows is the present: the views' image identity, the banner, the texts that end.

:class:`ScreenState` sits beside the main window and listens to the same session and widgets (its
slots connected first, so they run before the window's).  It moves the views on to a new
:class:`~fibrobot_gui.overlays.ImageKey` whenever what they show changes — the zoom, a new cycle
(a new sample), the stage moved, the live analysis switched off, live and offline swapped, the
mode, a wizard closed — and every overlay computed on the old image goes (those still in flight are not drawn);
the scale bars follow the current pixel size.  It keeps the banner (STOPPED with what was stopped
and Resume, PAUSED, RIG BUSY) and Esc as STOP ALL in every window, and ends the texts that
describe something over: the supervised prompt and the override panel after the cycle, a refused
zoom once the zoom is back.
"""

from __future__ import annotations

from PySide6.QtCore import QObject, Qt, QTimer
from PySide6.QtGui import QAction, QKeySequence

from fibrobot_core.automation.targets import pixel_size_on_glass
from fibrobot_core.zoom import same_zoom

BUSY_POLL_MS = 500  # the banner's RIG BUSY follows the wizards' runs at this rate
SAMPLE_AXES = ("stage.x", "stage.y", "rotary")  # the axes that move the sample under the cameras


class ScreenState(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.w = window
        self.in_cycle = False
        self.opening = True  # until the rig is open (or could not be)
        self._zoom: float | None = None
        self._live_sizes: list[float | None] = [None] * len(window.views)
        s, c = window.session, window.controls
        s.opened.connect(self._opened)
        s.imaging.connect(self._imaging)
        s.mode_changed.connect(self._mode_changed)  # (methods: a lambda would keep the window alive)
        s.stopped.connect(self._stopped)
        s.resumed.connect(window.banner.resumed)
        s.finished.connect(self._cycle_ended)
        s.refused.connect(self._cycle_ended)
        s.offline.connect(self._offline)
        s.error.connect(self._error)
        c.pause.connect(window.banner.set_paused)
        c.live.connect(self._live_analysis)
        c.autograsp.connect(self._cycle_starting)
        c.detect.connect(self._back_to_live)
        window.live_action.toggled.connect(self._live_view)
        window.devices.jog.connect(self._axis_moving)
        window.devices.move_to.connect(self._axis_moving)
        window.override.decided.connect(self._decided)
        window.banner.resume.connect(s.resume)
        # Esc is STOP ALL wherever the focus is, wizards included: an action's application shortcut
        # (Qt matches it in every window, where a QShortcut's stops at a dialog); a wizard's question
        # adds the action too
        window.stop_action = QAction("STOP ALL", window)
        window.stop_action.setShortcut(QKeySequence(Qt.Key.Key_Escape))
        window.stop_action.setShortcutContext(Qt.ShortcutContext.ApplicationShortcut)
        window.stop_action.triggered.connect(window._stop_all)
        window.addAction(window.stop_action)
        self._busy_timer = QTimer(self)
        self._busy_timer.timeout.connect(self._refresh_busy)
        self._busy_timer.start(BUSY_POLL_MS)
        self._refresh_busy()

    # -- the views' image ---------------------------------------------------------------------
    def new_view(self, why: str, *, scene3d: bool = True) -> None:
        """What the views show changed: overlays of before go (the 3D scene too, unless ``scene3d``
        is False: it comes from Detect and the cycles, not from the live analysis)."""
        s = self.w.session
        s.next_view(why)
        key = s.view_key()
        for v in self.w.views:
            v.show_image(key)
        if scene3d:
            self.w._scene_key = None
            self.w.view3d.show_scene([], None)

    def _back_to_live(self) -> None:
        """Detect and Auto-grasp work on the live frames: the live view comes back first."""
        if not self.w.live_action.isChecked():
            self.w.live_action.setChecked(True)

    def _live_view(self, on: bool) -> None:
        if on:  # the offline images' zoom and pan, overlays and pixel sizes go with them
            self.new_view("back to the live view")
            for v, size in zip(self.w.views, self._live_sizes):
                v.reset_view()
                v.set_pixel_size(size)

    def _offline(self, paths, images, results, overlays, seconds) -> None:
        """Before the window draws them: the views show the offline images (their key) at their pixel size."""
        key = overlays[0].key if overlays else None
        for v, r in zip(self.w.views, results):
            if key is not None:
                v.show_image(key)
            v.set_pixel_size(r.um_per_px)
        self.w._scene_key = None
        self.w.view3d.show_scene([], None)

    def _mode_changed(self, mode: str) -> None:
        self.new_view(f"mode {mode}")

    def _live_analysis(self, on: bool) -> None:
        if not on:
            self.new_view("live analysis off", scene3d=False)

    def _axis_moving(self, axis: str, _amount: float) -> None:
        """The stage carries the sample: moving it moves the fibers from under their overlays (the
        grippers' axes do not)."""
        if axis in SAMPLE_AXES:
            self.new_view(f"{axis} moved")

    def _opened(self, state) -> None:
        self.opening = False
        frames, shape = state.frames, state.image_shape
        if frames is not None:
            self._live_sizes = [pixel_size_on_glass(frames["N"].matrices[k], shape, frames["N"].glass_z_um)
                                for k in range(len(self.w.views))]
        self._zoom = state.zoom
        self.new_view("the rig opened")
        self._refresh_busy()

    def _imaging(self, state: dict) -> None:
        """The optics read back: a new zoom is a new image; the scale bars at the pixel size now."""
        zoom, calibrated = state.get("zoom"), state.get("calibrated_zoom")
        if zoom is not None:
            if self._zoom is not None and not same_zoom(zoom, self._zoom):
                self.new_view(f"zoom {zoom:.2f}")
            self._zoom = zoom
            if self.w.rig_frames is not None and calibrated:
                base = [pixel_size_on_glass(self.w.rig_frames["N"].matrices[k], self.w.image_shape,
                                            self.w.rig_frames["N"].glass_z_um) for k in range(len(self.w.views))]
                self._live_sizes = [b * calibrated / zoom for b in base]
            elif state.get("um_per_px"):
                self._live_sizes = [float(state["um_per_px"])] * len(self.w.views)
            if self.w.live_action.isChecked():
                for v, size in zip(self.w.views, self._live_sizes):
                    v.set_pixel_size(size)
        self.w.controls.imaging_changed(state)

    # -- cycles ---------------------------------------------------------------------------------
    def _cycle_starting(self) -> None:
        self._back_to_live()
        self.in_cycle = True
        self.new_view("a new cycle (a new sample on the simulated rig)")
        self.w.override.clear()
        for v in self.w.views:
            v.set_hollow(set())
        self._refresh_busy()

    def _cycle_ended(self, result) -> None:
        if not self.in_cycle:
            return
        self.in_cycle = False
        self.w.override.clear()
        if isinstance(result, str):
            self.w.statusBar().showMessage(f"cycle refused: {result.splitlines()[0]}")
        else:
            self.w.statusBar().showMessage(f"cycle {self.w.cycles_done + 1}: {result.outcome}"
                                           + (f" ({result.cause})" if result.cause else ""))
        self._refresh_busy()

    def _decided(self, decision) -> None:
        """The operator's answer went: the prompt ends; a rejected target leaves the views and the 3D
        view at once; forced points stay hollow until the cycle ends."""
        self.w.statusBar().showMessage(f"supervised: {decision.action} sent; the cycle goes on")
        if decision.action == "reject":
            for v in self.w.views:
                v.clear_overlays()
            self.w._scene_key = None
            self.w.view3d.show_scene([], None)
        forced = {o["gripper"] for o in decision.overrides if o.get("forced")}
        for v in self.w.views:
            v.set_hollow(forced)

    def _error(self, text: str) -> None:
        if self.opening and self.w.session.state is None:  # the rig could not be opened: not busy any more
            self.opening = False
            self._refresh_busy()

    # -- the banner -------------------------------------------------------------------------------
    def what_runs(self) -> list[str]:
        """What holds the rig now, in the operator's words."""
        out = []
        if self.opening:
            out.append("the rig's opening")
        if self.in_cycle:
            out.append(f"the auto-grasp cycle ({self.w.controls.current_step})")
        wizard = getattr(self.w, "wizard", None)
        if wizard is not None and wizard.isVisible() and wizard.running():
            out.append(wizard.running())
        return out

    def _stopped(self, why: str, problems: list) -> None:
        self.w.banner.stopped(why, self.what_runs() + ["every axis"], problems)

    def _refresh_busy(self) -> None:
        what = self.what_runs()
        if self.opening:
            what = ["opening the rig (the image kernels compiled, the simulated rig calibrated if it has no "
                    "calibration yet): Detect and Auto-grasp wait"]
        self.w.banner.set_busy("; ".join(what))
