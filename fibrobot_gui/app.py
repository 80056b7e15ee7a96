"""``fibrobot`` with no arguments (or ``fibrobot gui``): the operator application on the simulated rig."""

from __future__ import annotations

import sys


class _Screenshot:
    """Once the rig is open: one auto-grasp cycle, a detection on the next sample, then the picture.
    Its slots are methods of a QObject living on the UI thread, so the session's signals (emitted on
    the worker thread) are delivered here, queued."""

    def __new__(cls, window, session, path):
        from PySide6.QtCore import QObject, QTimer, Slot

        class Shooter(QObject):
            @Slot(object, object)
            def opened(self, *_):
                QTimer.singleShot(1500, window.controls.auto_button.click)

            @Slot(object)
            def finished(self, *_):
                QTimer.singleShot(500, session.detect)
                QTimer.singleShot(3500, self.shoot)

            @Slot()
            def shoot(self):
                # the screen's pixels: the 3D view draws with OpenGL, which a widget grab does not see
                shot = window.screen().grabWindow(window.winId())
                (shot if not shot.isNull() else window.grab()).save(path)
                print(f"screenshot saved to {path}", file=sys.stderr)

        shooter = Shooter(window)
        session.opened.connect(shooter.opened)
        session.finished.connect(shooter.finished)
        return shooter


def quick_calibration():
    """The first start on the simulated rig is calibrated with a smaller grid (about 15 s instead
    of 60), kept in the rig's calibration store for the next start."""
    from fibrobot_core.calibration.run import CalibrationSettings

    return CalibrationSettings(grid=(4, 4, 3), validation=(4, 4, 2))  # the rotary axis as usual: -30..30 by 5


def run_app(argv: list[str] | None = None, *, mode: str = "dry-fiber", calibration=None, seed: int = 0,
            screenshot: str | None = None, quit_after_s: float | None = None) -> int:
    try:
        from PySide6.QtCore import QTimer
        from PySide6.QtWidgets import QApplication
    except ImportError:
        print("fibrobot: error: the application needs the GUI packages: pip install -e \".[gui]\"", file=sys.stderr)
        return 2
    from fibrobot_core.calibration.store import default_store_folder
    from fibrobot_core.hardware.profile import load_profile
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    app = QApplication.instance() or QApplication(argv or sys.argv[:1])
    from fibrobot_core.automation.autograsp import DEFAULT_PROFILES

    store = default_store_folder(load_profile(DEFAULT_PROFILES[mode])) / "zoom-2x"
    session = RigSession(mode=mode, calibration=calibration, store_folder=store, seed=seed,
                         calibration_settings=quick_calibration())
    window = MainWindow(session, remember_layout=not screenshot)  # screenshots: the default 1600 x 1000 layout
    window.show()
    session.start()
    if screenshot:
        shooter = _Screenshot(window, session, screenshot)  # noqa: F841 (kept alive by the connections' owner)
        window._shooter = shooter
    if quit_after_s:
        QTimer.singleShot(int(quit_after_s * 1000), window.close)
    return app.exec()
