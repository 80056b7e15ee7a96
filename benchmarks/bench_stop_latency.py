"""STOP ALL latency (issue "operator trust": at most 50 ms from the click to the first stop command on the wire).

    QT_QPA_PLATFORM=offscreen python benchmarks/bench_stop_latency.py [--stops 10] [--test bond-shear|tensile|bending]

The main window on the simulated rig (paced to real time, live view and live
analysis on); an auto-grasp cycle is started, and at a random moment of it the
STOP ALL button is clicked (a real mouse click through QTest); the latency is
from the click to the first ``:S`` line the simulated controllers receive (their
own wall-clock receipt times).  Then Resume, and again.  With ``--test KIND``
a force test is started from the Tests tab instead (a fresh sample each time)
and STOP ALL clicked at a random moment of its pull, while it samples (issue 17:
the stop not delayed by the sampling); each test must end stopped with its
curve so far kept in the run folder.
"""

from __future__ import annotations

import argparse
import os
import random
import re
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

STOP_LINE = re.compile(rb":S\d+\r?\n?")  # S<ch>: a stop (not SCLS, SZF, SPL, ...)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stops", type=int, default=10, help="how many stops to time (default 10)")
    ap.add_argument("--seed", type=int, default=1, help="the random moments' seed")
    ap.add_argument("--test", choices=("bond-shear", "tensile", "bending"),
                    help="start this force test from the Tests tab and stop during its pull (default: auto-grasp "
                         "cycles, stopped at any moment)")
    args = ap.parse_args()
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401

    from fibrobot_core.automation.force_tests import EXTRA_MANIPULATORS, MODE_OF_KIND
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station
    from fibrobot_gui.app import quick_calibration
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    app = QApplication.instance() or QApplication([])
    tmp = tempfile.TemporaryDirectory()
    quick = quick_calibration()
    data = DataDir(Path(tmp.name))
    mode = MODE_OF_KIND[args.test] if args.test else "dry-fiber"
    Station(mode, calibration_settings=quick, data=data, also_needs=EXTRA_MANIPULATORS.get(args.test, ())).close()
    session = RigSession(mode=mode, data=data, seed=500, calibration_settings=quick)
    window = MainWindow(session, remember_layout=False)
    window.show()
    rng = random.Random(args.seed)
    latencies_ms: list[float] = []
    every_ms: list[float] = []  # to every controller's first stop
    steps_at_stop: list[str] = []
    state = {"clicked": None, "step": "", "pulling": False, "done": None, "sample": 100, "tests": [], "untested": 0,
             "late": 0, "kept": 0}

    def units():
        return list(session.station.bench.simulation.devices.units.values())  # (a benchmark may look inside)

    def first_stops_after(t: float) -> list[float]:
        """Each unit's first stop (``:S<ch>``) received at or after ``t``."""
        found = []
        for unit in units():
            first = None
            for line, at in zip(reversed(unit.received), reversed(unit.received_at)):
                if at < t:
                    break
                if STOP_LINE.fullmatch(line):
                    first = at
            if first is not None:
                found.append(first)
        return found

    def click_stop():
        if args.test and state["done"] is not None:  # the test ended before this moment came: not a stop in it
            state["late"] += 1
            QTimer.singleShot(1500, next_test)
            return
        state["clicked"] = time.monotonic()
        steps_at_stop.append(state["step"])
        QTest.mouseClick(window.controls.stop_button, Qt.MouseButton.LeftButton)
        if not args.test:
            QTimer.singleShot(300, measure)
        elif state["done"] is not None:  # (ended meanwhile)
            finish_test()

    def measure():
        found = first_stops_after(state["clicked"])
        latencies_ms.append((min(found) - state["clicked"]) * 1000 if found else float("nan"))
        every_ms.append((max(found) - state["clicked"]) * 1000 if len(found) == len(units()) else float("nan"))
        print(f"stop {len(latencies_ms)} during '{steps_at_stop[-1]}': "
              f"{latencies_ms[-1]:.1f} ms (every controller's: {every_ms[-1]:.1f} ms)", flush=True)
        session.resume()
        if args.test:
            return
        if len(latencies_ms) >= args.stops:
            QTimer.singleShot(500, app.quit)
        else:
            QTimer.singleShot(1500, start_cycle)

    def start_cycle():
        window.controls.auto_button.click()
        QTimer.singleShot(int(rng.uniform(1.0, 6.0) * 1000), click_stop)

    def start_test():
        state.update(sample=state["sample"] + 1, pulling=False, clicked=None, done=None)
        session.on_station("new_sample", state["sample"])  # (queued on the worker before the test)
        window.results_tabs.setCurrentWidget(window.force_tests)
        window.force_tests.kind.setCurrentText(args.test)
        window.force_tests.start_button.click()

    def next_test():
        if len(latencies_ms) >= args.stops:
            QTimer.singleShot(500, app.quit)
        else:
            start_test()

    def finish_test():
        """The test stopped has ended (its cycle in the safe state): the stop's latency, how the test ended."""
        test = state["done"]
        if not str(test.get("ended", "")).startswith("stopped"):  # the stop came after the pull's end
            state["late"] += 1
            session.resume()
        else:
            measure()
            state["tests"].append(test)
            path = Path(session.station.run.folder) / test["curve_file"] if test.get("curve_file") else None
            state["kept"] += bool(path is not None and path.exists() and test.get("samples", 0) > 0)
            print(f"  the test ended: {test.get('ended')}; {test.get('samples')} samples in {test.get('curve_file')}",
                  flush=True)
        QTimer.singleShot(1500, next_test)

    class Driver(QObject):
        @Slot(object)
        def opened(self, *_):
            session.live_analysis = True
            QTimer.singleShot(2000, start_test if args.test else start_cycle)

        @Slot(str, int, int)
        def step(self, name, *_):
            state["step"] = name

        @Slot(object, object)
        def samples(self, *_):
            if not state["pulling"]:  # the pull's first samples: the stop at a random moment of it
                state["pulling"] = True
                QTimer.singleShot(int(rng.uniform(0.05, 1.5) * 1000), click_stop)

        @Slot(object, str, object)
        def test_done(self, test, outcome, cause):
            state["done"] = test or {}
            if not state["pulling"]:
                state["untested"] += 1
                print(f"no test ({outcome}: {cause}): another sample", flush=True)
                QTimer.singleShot(1500, next_test)
            elif state["clicked"] is not None:
                finish_test()
            # else: the moment to stop has not come yet; click_stop sees the test ended

        @Slot(str)
        def error(self, message):
            print("error:", message, flush=True)

    driver = Driver()
    session.opened.connect(driver.opened)
    session.step.connect(driver.step)
    session.error.connect(driver.error)
    session.test_samples.connect(driver.samples)
    session.test_done.connect(driver.test_done)
    session.start()
    app.exec()
    window.close()
    lat, every = np.array(latencies_ms), np.array(every_ms)
    if not args.test:
        print(f"STOP ALL click to the first stop command on the wire, {len(lat)} stops at random moments of cycles "
              f"(paced simulated rig, live view and analysis on): median {np.nanmedian(lat):.1f} ms, max "
              f"{np.nanmax(lat):.1f} ms (target <= 50 ms); none missing: {not np.isnan(lat).any()}")
        return
    print(f"STOP ALL click during a {args.test} test's pull (started from the Tests tab, its live curve drawn; paced "
          f"simulated rig, live view and analysis on), {len(lat)} stops: to the first stop command on the wire "
          f"median {np.nanmedian(lat):.1f} ms, max {np.nanmax(lat):.1f} ms; to every controller's median "
          f"{np.nanmedian(every):.1f} ms, max {np.nanmax(every):.1f} ms (target <= 50 ms); none missing: "
          f"{not np.isnan(every).any()}; every test ended stopped with its curve so far in the run folder: "
          f"{state['kept']}/{len(lat)} ({state['late']} moments came after the pull's end, {state['untested']} "
          "samples gave no test: not counted)")

if __name__ == "__main__":
    main()
