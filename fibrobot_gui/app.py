"""``fibrobot`` with no arguments (or ``fibrobot gui``): the operator application on the simulated rig."""

from __future__ import annotations

import sys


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
        def shoot():
            # the screen's pixels: the 3D view draws with OpenGL, which a widget grab does not see
            shot = window.screen().grabWindow(window.winId())
            (shot if not shot.isNull() else window.grab()).save(screenshot)
            print(f"screenshot saved to {screenshot}", file=sys.stderr)
        # once open: one auto-grasp cycle, then a detection on the next sample, then the picture
        session.opened.connect(lambda *_: QTimer.singleShot(1500, window.controls.auto_button.click))
        session.finished.connect(lambda *_: QTimer.singleShot(500, lambda: (session.detect(),
                                                                           QTimer.singleShot(3000, shoot))))
    if quit_after_s:
        QTimer.singleShot(int(quit_after_s * 1000), window.close)
    return app.exec()
