"""The operator manual's screen-state pictures, made by driving the application on the simulated rig.

    Xvfb :77 -screen 0 1600x1000x24 &
    DISPLAY=:77 .venv/bin/python docs/screenshots/make_state_shots.py [--data-dir DIR] [--out docs/screenshots]

1. live_overlays_legend.png: Live analysis on, after a Detect (both views, the legend under them);
2. supervised_proposal_3d.png: a supervised cycle's proposal in the views and the 3D view;
3. stopped_banner.png: STOP ALL during an auto-grasp cycle's approach (the banner, Resume).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data-dir", default=None)
    p.add_argument("--out", default=str(Path(__file__).resolve().parent))
    args = p.parse_args()
    from PySide6.QtCore import QObject, QTimer, Slot
    from PySide6.QtWidgets import QApplication

    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_gui.app import collect_on_ui_thread, grab_window, quick_calibration
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    app = QApplication(sys.argv[:1])
    collector = collect_on_ui_thread()  # noqa: F841
    session = RigSession(mode="dry-fiber", seed=301, data=DataDir.chosen(args.data_dir),
                         calibration_settings=quick_calibration())
    window = MainWindow(session, remember_layout=False)
    window.show()
    out = Path(args.out)
    saved = []

    class Driver(QObject):
        stage = "opening"

        def shoot(self, name: str) -> None:
            print(f"shooting {name}", file=sys.stderr, flush=True)
            path = out / name
            ok = grab_window(window).save(str(path))
            print(f"{'saved' if ok else 'NOT saved'}: {path}", file=sys.stderr)
            if ok:
                saved.append(path)

        @Slot(object)
        def opened(self, _state):
            if self.stage != "opening":
                return
            self.stage = "live"
            window.controls.live_box.setChecked(True)
            QTimer.singleShot(1500, window.controls.detect_button.click)
            QTimer.singleShot(6000, self.live_shot)

        @Slot()
        def live_shot(self):
            self.shoot("live_overlays_legend.png")
            window.controls.live_box.setChecked(False)
            window.controls.supervised_box.setChecked(True)
            self.stage = "supervised"
            window.controls.auto_button.click()

        @Slot(object)
        def proposal(self, _p):
            if self.stage == "supervised":
                self.stage = "accepting"
                QTimer.singleShot(2500, self.proposal_shot)

        @Slot()
        def proposal_shot(self):
            self.shoot("supervised_proposal_3d.png")
            window.override.accept_button.click()

        @Slot(object)
        def finished(self, _r):
            if self.stage == "accepting":
                self.stage = "cycle"
                window.controls.supervised_box.setChecked(False)
                QTimer.singleShot(1000, window.controls.auto_button.click)

        @Slot(str, int, int)
        def step(self, name, *_):
            if self.stage == "cycle" and name in ("approach", "descend"):
                self.stage = "stopping"
                QTimer.singleShot(300, window.controls.stop_button.click)
                QTimer.singleShot(2000, self.stop_shot)

        @Slot()
        def stop_shot(self):
            self.shoot("stopped_banner.png")
            QTimer.singleShot(300, window.close)
            QTimer.singleShot(600, app.quit)

    driver = Driver(window)
    session.opened.connect(driver.opened)
    session.proposal.connect(driver.proposal)
    session.finished.connect(driver.finished)
    session.step.connect(driver.step)
    QTimer.singleShot(900_000, app.quit)  # a safety net
    session.start()
    app.exec()
    return 0 if len(saved) == 3 else 1


if __name__ == "__main__":
    sys.exit(main())
