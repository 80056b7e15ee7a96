"""STOP ALL latency (issue "operator trust": at most 50 ms from the click to the first stop command on the wire).

    QT_QPA_PLATFORM=offscreen python benchmarks/bench_stop_latency.py [--stops 10]

The main window on the simulated rig (paced to real time, live view and live
analysis on); an auto-grasp cycle is started, and at a random moment of it the
STOP ALL button is clicked (a real mouse click through QTest); the latency is
from the click to the first ``:S`` line the simulated controllers receive (their
own wall-clock receipt times).  Then Resume, and again.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from PySide6.QtCore import QObject, Qt, QTimer, Slot  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stops", type=int, default=10, help="how many stops to time (default 10)")
    ap.add_argument("--seed", type=int, default=1, help="the random moments' seed")
    args = ap.parse_args()
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401

    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station
    from fibrobot_gui.app import quick_calibration
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    app = QApplication.instance() or QApplication([])
    tmp = tempfile.TemporaryDirectory()
    quick = quick_calibration()
    data = DataDir(Path(tmp.name))
    Station("dry-fiber", calibration_settings=quick, data=data).close()
    session = RigSession(mode="dry-fiber", data=data, seed=500, calibration_settings=quick)
    window = MainWindow(session, remember_layout=False)
    window.show()
    rng = random.Random(args.seed)
    latencies_ms: list[float] = []
    steps_at_stop: list[str] = []
    state = {"clicked": None, "step": ""}

    def units():
        return list(session.station.bench.simulation.devices.units.values())  # (a benchmark may look inside)

    def first_stop_after(t: float) -> float | None:
        found = []
        for unit in units():
            for line, at in zip(reversed(unit.received), reversed(unit.received_at)):
                if at < t:
                    break
                if line.startswith(b":S") and not line.startswith(b":SC"):
                    found.append(at)
        return min(found) if found else None

    def click_stop():
        state["clicked"] = time.monotonic()
        steps_at_stop.append(state["step"])
        QTest.mouseClick(window.controls.stop_button, Qt.MouseButton.LeftButton)
        QTimer.singleShot(300, measure)

    def measure():
        at = first_stop_after(state["clicked"])
        latencies_ms.append(float("nan") if at is None else (at - state["clicked"]) * 1000)
        print(f"stop {len(latencies_ms)} during '{steps_at_stop[-1]}': "
              f"{latencies_ms[-1]:.1f} ms", flush=True)
        session.resume()
        if len(latencies_ms) >= args.stops:
            QTimer.singleShot(500, app.quit)
        else:
            QTimer.singleShot(1500, start_cycle)

    def start_cycle():
        window.controls.auto_button.click()
        QTimer.singleShot(int(rng.uniform(1.0, 6.0) * 1000), click_stop)

    class Driver(QObject):
        @Slot(object)
        def opened(self, *_):
            session.live_analysis = True
            QTimer.singleShot(2000, start_cycle)

        @Slot(str, int, int)
        def step(self, name, *_):
            state["step"] = name

        @Slot(str)
        def error(self, message):
            print("error:", message, flush=True)

    driver = Driver()
    session.opened.connect(driver.opened)
    session.step.connect(driver.step)
    session.error.connect(driver.error)
    session.start()
    app.exec()
    window.close()
    lat = np.array(latencies_ms)
    print(f"STOP ALL click to the first stop command on the wire, {len(lat)} stops at random moments of cycles "
          f"(paced simulated rig, live view and analysis on): median {np.nanmedian(lat):.1f} ms, max "
          f"{np.nanmax(lat):.1f} ms (target <= 50 ms); none missing: {not np.isnan(lat).any()}")


if __name__ == "__main__":
    main()
