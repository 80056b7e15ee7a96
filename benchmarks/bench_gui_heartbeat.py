"""The application's responsiveness (issue 8): UI-thread heartbeat gaps (p99 at
most 50 ms), both live views' frame rate (9 fps or more with overlays on),
frame-to-screen latency (median at most 150 ms) and start-up to a live window
(at most 5 s, compile caches warm).

    QT_QPA_PLATFORM=offscreen python benchmarks/bench_gui_heartbeat.py [--cycles 3] [--live-hz 10]

The main window on the simulated rig with both camera views live, live
analysis on (its overlays drawn), and auto-grasp cycles running; a 10 ms timer
on the UI thread records the gaps between its ticks.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

_T0 = time.perf_counter()
import numpy as np  # noqa: E402
from PySide6.QtCore import QElapsedTimer, QObject, QTimer, Slot  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=3, help="auto-grasp cycles (0: live view and analysis only, 10 s)")
    ap.add_argument("--live-hz", type=float, default=10.0, help="the live views' grab rate (the application's)")
    ap.add_argument("--realtime-motion", action="store_true",
                    help="the simulated rig in real time, as on a rig whose cycles mostly wait for the axes "
                         "(default, as the application: a virtual clock, cycles as fast as they compute, "
                         "a harsher load)")
    args = ap.parse_args()
    t_launch = time.perf_counter()
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401 (the 3D view's, imported by the window)

    from fibrobot_gui.app import quick_calibration
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession
    import_s = time.perf_counter() - _T0

    app = QApplication.instance() or QApplication([])
    from fibrobot_gui.app import collect_on_ui_thread

    collector = collect_on_ui_thread()  # noqa: F841 (as the application does)
    tmp = tempfile.TemporaryDirectory()
    quick = quick_calibration()
    # calibrate first (the first start's one-off), then time a start as the operator sees it
    store = Path(tmp.name) / "store"
    from fibrobot_core.automation.autograsp import Autograsp
    from fibrobot_core.calibration.store import CalibrationStore

    auto = Autograsp("dry-fiber", calibration_settings=quick)
    for cal in auto.calibrations.values():
        CalibrationStore(store).save(cal.document)
    auto.close()
    t_launch = time.perf_counter()
    session = RigSession(mode="dry-fiber", store_folder=store, seed=400, live_hz=args.live_hz,
                         realtime=args.realtime_motion,
                         calibration_settings=quick, run_dir=Path(tmp.name) / "runs")
    window = MainWindow(session, remember_layout=False)
    window.show()
    gaps: list[float] = []
    analysed_at: list[float] = []
    counts = {"frames": 0, "detections": 0, "cycles": 0, "first_frame_s": None, "measured_frames": 0}
    clock = QElapsedTimer()
    beat = QTimer()
    beat.setInterval(10)
    last = [None]

    def tick():
        now = clock.elapsed()
        if last[0] is not None:
            gaps.append(now - last[0])
        last[0] = now
    beat.timeout.connect(tick)
    t_start = [0.0]

    class Driver(QObject):
        """Slots on the UI thread: the session's signals come from its worker thread."""

        @Slot(object, object)
        def opened(self, *_):
            session.live_analysis = True
            window.frame_latencies_s.clear()
            gaps.clear()
            clock.start()
            beat.start()
            t_start[0] = time.perf_counter()
            if args.cycles:
                QTimer.singleShot(3000, window.controls.auto_button.click)
            else:  # live view and live analysis alone
                QTimer.singleShot(10000, app.quit)

        @Slot(object)
        def finished(self, result):
            counts["cycles"] += 1
            print(f"cycle {counts['cycles']}: {result.outcome} {result.cause or ''}", flush=True)
            if counts["cycles"] < args.cycles:
                QTimer.singleShot(500, window.controls.auto_button.click)
            else:
                QTimer.singleShot(2000, app.quit)

        @Slot(str)
        def error(self, message):
            print("error:", message, flush=True)
            if not gaps:
                app.quit()

        @Slot(list, object)
        def frame(self, *_):
            counts["frames"] += 1
            if counts["first_frame_s"] is None:
                counts["first_frame_s"] = time.perf_counter() - t_launch
            if beat.isActive() and session.busy is False:
                counts["measured_frames"] += 1

        @Slot(list, list, float)
        def analysed(self, *_):
            counts["detections"] += 1
            analysed_at.append(time.perf_counter())
    driver = Driver()
    session.opened.connect(driver.opened)
    session.finished.connect(driver.finished)
    session.error.connect(driver.error)
    session.frames.connect(driver.frame)
    session.live_objects.connect(driver.analysed)
    session.start()
    app.exec()
    wall = time.perf_counter() - t_start[0]
    window.close()
    g = np.array(gaps)
    print(f"UI heartbeat over {wall:.0f} s (live view {args.live_hz:g} Hz on both cameras, live analysis, {counts['cycles']} "
          f"auto-grasp cycles, motion on a {'real-time' if args.realtime_motion else 'virtual'} clock): gap median {np.median(g):.1f} ms, p99 {np.percentile(g, 99):.1f} ms, "
          f"max {g.max():.0f} ms; {np.mean(g > 50) * 100:.2f}% of gaps over 50 ms (target: none)")
    lat = np.array(window.frame_latencies_s) * 1000
    steady = [t for t in analysed_at if t - t_start[0] > 2.0]  # after the first two seconds
    rate = (len(steady) - 1) / (steady[-1] - steady[0]) if len(steady) > 2 else float("nan")
    print(f"frame pairs shown {counts['frames'] / wall:.1f} /s over the whole run (live view pauses while a cycle "
          f"has the cameras); live analyses {rate:.1f} /s per camera while analysing (both cameras each time, in "
          "parallel, beside the acquisition; target >= 4)")
    print(f"frame-to-screen latency (grab start to drawn): median {np.median(lat):.0f} ms, p90 "
          f"{np.percentile(lat, 90):.0f} ms (target: median <= 150 ms); start-up to the first live frame "
          f"{counts['first_frame_s']:.2f} s (target <= 5 s, compile caches warm), after {import_s:.2f} s of imports")


if __name__ == "__main__":
    main()
