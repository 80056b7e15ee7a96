"""The imaging setup wizard: for the current zoom level, the exposure, gain and
backlight, the segmentation thresholds with a live preview, and the scale
check, saved as that zoom level's imaging profile.

The thesis found that thresholds, debris size and spur length depend on the
zoom and the exposure and must be tuned per zoom level.  While the wizard is
open the camera views run the live analysis with the parameters being tried
(the segmentation drawn on both views), and each analysis brings the counts
tuned by: objects, fibers, bonds, debris, objects broken by the thresholds,
saturated pixels.  The flat-field page captures each camera's dark frame
(backlight off) and backlight frame (no sample: on the simulated rig the
simulator takes the sample away and puts it back; on a real rig the operator
removes it first) and shows the corrected view beside the raw one; the
capture is tried on the live analysis at once and kept with the profile.
Finish saves the profile (applied again whenever the
optics reach this zoom); Cancel puts back the settings found at the start
and drops a capture.
Esc is the application's STOP ALL here too: it never closes the wizard.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtGui import QImage, QPixmap
from PySide6.QtWidgets import (
    QCheckBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWizard,
    QWizardPage,
)

from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.automation.imaging_profile import ImagingProfile
from fibrobot_core.errors import ParameterError
from fibrobot_core.params import params_from_mapping, params_to_mapping
from fibrobot_core.zoom import same_zoom
from fibrobot_gui.widgets.parameters_panel import ParametersPanel

#: the parameters the thesis found to depend on zoom and exposure, tuned on the thresholds page
TUNED = (("segmentation", "method"), ("segmentation", "t_low"), ("segmentation", "t_high"),
         ("segmentation", "t_step"), ("segmentation", "global_threshold"),
         ("segmentation", "max_debris_diameter_px"), ("skeleton", "max_spur_um"))
SATURATION_LIMIT_PERCENT = 0.5  # more of the frame at full scale: fibers lose their ridge, widths grow
SCALE_TOLERANCE = 0.03  # the optics' table and the calibration may differ by this share of the pixel size


class _CountsLabel(QLabel):
    def __init__(self):
        super().__init__("waiting for the live analysis…")
        self.setWordWrap(True)

    def show_counts(self, cameras: list[str], stats: list) -> None:
        lines = []
        for name, st in zip(cameras, stats):
            if st is None:
                continue
            c = st["counts"]
            sat = st["saturated_percent"]
            warn = " <b style='color:#b00020'>saturated: lower the exposure or the backlight</b>" \
                if sat > SATURATION_LIMIT_PERCENT else ""
            if c is None:  # the frame could not be analysed (e.g. half of it saturated)
                lines.append(f"<b>{name}</b>: <span style='color:#b00020'>not analysed: {st['error']}</span>; "
                             f"saturated {sat:.2f} %{warn}")
                continue
            broken = f" <b style='color:#b00020'>{c.broken} broken</b>" if c.broken else " 0 broken"
            lines.append(f"<b>{name}</b>: {c.objects} objects ({c.fibers} fibers, {c.bonds} bonds), "
                         f"{c.debris} debris,{broken}, {c.border} at the border; background grey "
                         f"{st['background_grey']:.0f}, brightest {st['bright_grey']:.0f}, saturated "
                         f"{sat:.2f} %{warn}")
        self.setText("<br>".join(lines) or "no analysis yet")


class ExposurePage(QWizardPage):
    def __init__(self, wiz: ImagingWizard):
        super().__init__()
        self.wiz = wiz
        self.setTitle("Exposure and light")
        self.setSubTitle("Fibers bright and the background dark, with (almost) no pixel at full scale.")
        form = QFormLayout(self)
        self.zoom = QLabel("")
        form.addRow("zoom", self.zoom)

        def spin(lo, hi, decimals, unit, key):
            w = QDoubleSpinBox()
            w.setRange(lo, hi)
            w.setDecimals(decimals)
            w.setSuffix(f" {unit}")
            w.setKeyboardTracking(False)
            w.valueChanged.connect(lambda v, key=key: wiz.session.set_imaging({key: v}))
            return w
        self.exposure = spin(10, 10_000_000, 0, "µs", "exposure_us")
        self.gain = spin(0, 40, 1, "dB", "gain_db")
        self.backlight = spin(0, 100, 0, "%", "backlight_percent")
        form.addRow("exposure", self.exposure)
        form.addRow("gain", self.gain)
        form.addRow("backlight", self.backlight)
        self.counts = _CountsLabel()
        form.addRow(self.counts)

    def show_state(self, state: dict) -> None:
        for w, key in ((self.exposure, "exposure_us"), (self.gain, "gain_db"), (self.backlight, "backlight_percent")):
            w.blockSignals(True)
            w.setValue(float(state[key]))
            w.blockSignals(False)
        if "zoom" in state:
            self.zoom.setText(f"{state['zoom']:.2f}X ({state['um_per_px']:.3f} µm/px by the optics' table)")


def grey_pixmap(image: np.ndarray) -> QPixmap:
    """An 8-bit grey image as a pixmap (copied: the array may go)."""
    image = np.ascontiguousarray(image)
    h, w = image.shape
    return QPixmap.fromImage(QImage(image.data, w, h, w, QImage.Format.Format_Grayscale8).copy())


class FlatFieldPage(QWizardPage):
    """The dark and backlight frames of each camera, and the corrected view beside the raw one."""

    def __init__(self, wiz: ImagingWizard):
        super().__init__()
        self.wiz = wiz
        self.setTitle("Flat field")
        self.setSubTitle("The dark frame (backlight off) and the backlight frame (no sample in view) of each "
                         "camera: the analysis corrects the uneven light and the sensor's defects by them when "
                         "the illumination method is 'flat-field'. Capture them at the exposure and gain set "
                         "before; a change of either, or 7 days, makes them stale.")
        lay = QVBoxLayout(self)
        self.removed = QCheckBox("the sample is off the stage (a real rig: take it away first, put it back after)")
        self.capture = QPushButton("Capture dark and backlight frames")
        self.capture.clicked.connect(self.capture_frames)
        self.state = QLabel("no flat field yet")
        self.state.setWordWrap(True)
        views = QHBoxLayout()
        self.raw, self.corrected = QLabel("raw"), QLabel("corrected")
        for label in (self.raw, self.corrected):
            label.setAlignment(Qt.AlignmentFlag.AlignCenter)
            label.setMinimumSize(160, 120)
            views.addWidget(label)
        for w in (self.removed, self.capture, self.state):
            lay.addWidget(w)
        lay.addLayout(views)
        self.counts = _CountsLabel()
        lay.addWidget(self.counts)

    def capture_frames(self) -> None:
        station = self.wiz.session.station
        if station is None:
            return
        removed = self.removed.isChecked()
        self.state.setText("capturing: backlight off for the dark frames, then the backlight frames without "
                           "the sample…")
        self.wiz.session.call(lambda: (station.imaging.capture_flat_field(sample_removed=removed),
                                       station.imaging.report(station.zoom)), "capturing the flat field")

    def show_state(self, state: dict) -> None:
        ff = state.get("flat_field")
        if not ff:
            self.state.setText("no flat field yet: the analysis estimates the background from each frame")
            return
        where = "captured now (saved with the profile)" if ff["source"] == "capture" else "the profile's"
        stale = f" <b style='color:#b00020'>stale: {ff['stale']}</b>" if ff["stale"] else ""
        self.state.setText(f"flat field {where}, {ff['captured_at']}{stale}")

    def show_previews(self, stats: list) -> None:
        first = next((st for st in stats if st is not None), None)
        previews = None if first is None else first.get("previews")
        if previews is None:
            return
        for label, image, what in ((self.raw, previews[0], "raw"), (self.corrected, previews[1], "corrected")):
            label.setPixmap(grey_pixmap(image).scaledToWidth(max(160, label.width()),
                                                             Qt.TransformationMode.SmoothTransformation))
            label.setToolTip(f"{self.wiz.cameras[0] if self.wiz.cameras else 'camera'}: {what} (grey x 4)")


class ThresholdsPage(QWizardPage):
    def __init__(self, wiz: ImagingWizard):
        super().__init__()
        self.wiz = wiz
        self.setTitle("Thresholds")
        self.setSubTitle("Each change is tried at once on both views (the segmentation drawn on them): "
                         "every fiber found whole, none broken, debris set aside.")
        form = QFormLayout(self)
        self.editors = {}
        fields = {(s.name, f.name): f for s in dataclasses.fields(VisionParams)
                  for f in dataclasses.fields(s.default_factory())}
        start = params_to_mapping(wiz.start_vision)
        for key in TUNED:
            f = fields[key]
            editor = ParametersPanel._editor(f, start[key[0]][key[1]])
            unit = f.metadata.get("unit", "")
            form.addRow(f"{key[1]}" + (f" ({unit})" if unit else ""), editor)
            signal = getattr(editor, "valueChanged", None) or editor.currentTextChanged
            signal.connect(self.try_params)
            self.editors[key] = editor
        self.message = QLabel("")
        self.message.setWordWrap(True)
        form.addRow(self.message)
        self.counts = _CountsLabel()
        form.addRow(self.counts)

    def values(self) -> dict:
        data = params_to_mapping(self.wiz.trial)
        for (section, name), e in self.editors.items():
            data[section][name] = e.currentText() if hasattr(e, "currentText") else e.value()
        return data

    def try_params(self, *_):
        try:
            params = params_from_mapping(type(self.wiz.trial), self.values())  # (the station's whole tree)
        except ParameterError as exc:
            self.message.setText(f"<span style='color:#b00020'>not tried: {exc}</span>")
            return
        self.message.setText("tried on the live views")
        self.wiz.trial = params
        self.wiz.session.vision_params = params


class ScalePage(QWizardPage):
    def __init__(self, wiz: ImagingWizard):
        super().__init__()
        self.wiz = wiz
        self.setTitle("Scale")
        self.setSubTitle("µm per pixel by the optics' magnification table and by each camera's calibration.")
        lay = QVBoxLayout(self)
        self.text = QLabel("waiting for the live analysis…")
        self.text.setWordWrap(True)
        lay.addWidget(self.text)

    def show_scale(self, state: dict, stats: list) -> None:
        if "um_per_px" not in state:
            self.text.setText("this rig has no motorized optics: the calibration's scale is used")
            return
        table = state["um_per_px"]
        lines = [f"optics' table at {state['zoom']:.2f}X: <b>{table:.3f} µm/px</b>"]
        off_zoom = not same_zoom(state["zoom"], state["calibrated_zoom"])
        for name, st in zip(self.wiz.cameras, stats):
            if st is None:
                continue
            # a tilted camera's footprint is longer across its tilt axis by 1/cos(tilt): the table is
            # compared with the shorter step, along the tilt axis
            du, dv = st["um_per_px_uv"]
            cal = min(du, dv)
            diff = cal / table - 1.0
            flag = " <b style='color:#b00020'>differs: check the magnification table or calibrate again</b>" \
                if abs(diff) > SCALE_TOLERANCE else " agrees"
            lines.append(f"{name}, calibration on the glass: {du:.3f} µm along u, {dv:.3f} µm along v; along "
                         f"the tilt axis {cal:.3f} µm/px ({diff * 100:+.1f} %){flag}")
        if off_zoom:
            lines.append(f"<i>the calibrations are for {state['calibrated_zoom']:g}X; their scale is shown for this "
                         "zoom, and sequences need a calibration here</i>")
        self.text.setText("<br>".join(lines))


class SavePage(QWizardPage):
    def __init__(self, wiz: ImagingWizard):
        super().__init__()
        self.wiz = wiz
        self.setTitle("Save the imaging profile")
        lay = QVBoxLayout(self)
        self.text = QLabel("")
        self.text.setWordWrap(True)
        lay.addWidget(self.text)

    def initializePage(self) -> None:  # noqa: N802 (Qt's name)
        try:
            p = self.wiz.profile()
        except (KeyError, IndexError, TypeError):
            self.text.setText("<span style='color:#b00020'>no settings read back from the devices yet: wait for the "
                              "live view, then come back to this page</span>")
            return
        where = self.wiz.session.imaging_store.folder if self.wiz.session.imaging_store else "(no store)"
        seg = p.vision.segmentation
        self.text.setText(
            f"zoom {p.zoom:.2f}X: exposure {p.exposure_us:g} µs, gain {p.gain_db:g} dB, backlight "
            f"{p.backlight_percent:g} %, {p.um_per_px:.3f} µm/px; segmentation {seg.method}, T_low {seg.t_low}, "
            f"T_high {seg.t_high}, debris below {seg.max_debris_diameter_px:g} px, spurs up to "
            f"{p.vision.skeleton.max_spur_um:g} µm.<br>Finish saves it in {where} and applies it whenever the "
            "optics reach this zoom.")


class ImagingWizard(QWizard):
    def __init__(self, session, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Imaging setup")
        self.session = session
        self.saved_to = None
        self.error: str | None = None
        self.state: dict = {}
        self.stats: list = []
        self.cameras = list(session.state.cameras)
        self._session_vision = session.vision_params  # the station's tree (RunParams; None before it opens)
        self.start_vision = session.vision_params or VisionParams()
        self.trial = self.start_vision
        self._start_live = session.live_analysis
        self.exposure_page = ExposurePage(self)
        self.flat_field_page = FlatFieldPage(self)
        self.thresholds_page = ThresholdsPage(self)
        self.scale_page = ScalePage(self)
        self.save_page = SavePage(self)
        for page in (self.exposure_page, self.flat_field_page, self.thresholds_page, self.scale_page,
                     self.save_page):
            self.addPage(page)
        session.imaging.connect(self.show_state)
        session.live_counts.connect(self.show_counts)
        session.want_counts = True
        session.live_analysis = True
        session.set_imaging({})  # read the settings back
        self.resize(560, 600)

    def keyPressEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        """Esc is the application's STOP ALL (its shortcut); it never cancels the wizard unasked."""
        if event.key() == Qt.Key.Key_Escape:
            event.accept()
            return
        super().keyPressEvent(event)

    @property
    def start_state(self) -> dict:
        return getattr(self, "_start_state", {})

    def show_state(self, state: dict) -> None:
        if not hasattr(self, "_start_state"):
            self._start_state = dict(state)
        self.state = state
        self.exposure_page.show_state(state)
        self.flat_field_page.show_state(state)
        self.scale_page.show_scale(state, self.stats)

    def show_counts(self, stats: list) -> None:
        self.stats = stats
        self.exposure_page.counts.show_counts(self.cameras, stats)
        self.flat_field_page.counts.show_counts(self.cameras, stats)
        self.flat_field_page.show_previews(stats)
        self.thresholds_page.counts.show_counts(self.cameras, stats)
        if self.state:
            self.scale_page.show_scale(self.state, stats)

    def profile(self) -> ImagingProfile:
        s = self.state
        return ImagingProfile(zoom=float(s.get("zoom", s.get("calibrated_zoom", 1.0))), exposure_us=s["exposure_us"],
                              gain_db=s["gain_db"], backlight_percent=s["backlight_percent"],
                              um_per_px=float(s.get("um_per_px") or self.stats[0]["um_per_px"]), vision=self.trial)

    def _end(self) -> None:
        self.session.want_counts = False
        self.session.live_analysis = self._start_live
        for signal, slot in ((self.session.imaging, self.show_state), (self.session.live_counts, self.show_counts)):
            try:
                signal.disconnect(slot)
            except (RuntimeError, TypeError):
                pass

    def accept(self) -> None:
        store = self.session.imaging_store
        try:
            if store is None:
                raise ParameterError("this session has no imaging profile folder")
            self.saved_to = self.session.station.imaging.save_profile(self.profile())  # with its flat field
        except (ParameterError, KeyError, IndexError) as exc:
            self.error = f"not saved: {exc}"
            self.save_page.text.setText(f"<span style='color:#b00020'>{self.error}</span>")
            return  # the wizard stays open: nothing lost
        self.session.vision_params = self.trial
        self.session.vision_applied.emit(self.trial)
        self._end()
        super().accept()

    def reject(self) -> None:
        """Cancel: the settings found at the start are put back, a flat field captured here dropped."""
        if self.session.station is not None:
            self.session.station.imaging.drop_capture()
        self.session.vision_params = self._session_vision
        back = {k: self.start_state[k] for k in ("exposure_us", "gain_db", "backlight_percent")
                if k in self.start_state}
        if back:
            self.session.set_imaging(back)
        self._end()
        super().reject()
