"""The application's responsiveness (issue 8): UI-thread heartbeat gaps (p99 at
most 50 ms), both live views' frame rate (9 fps or more with overlays on),
frame-to-screen latency (median at most 150 ms) and start-up to a live window
(at most 5 s, compile caches warm).

    QT_QPA_PLATFORM=offscreen python benchmarks/bench_gui_heartbeat.py [--cycles 3] [--live-hz 10]
        [--test bond-shear|tensile|bending]

The main window on the simulated rig with both camera views live, live
analysis on (its overlays drawn), and auto-grasp cycles running (with ``--test``: force
tests started from the Tests tab, its live force curve drawn as they sample); a 10 ms
timer on the UI thread records the gaps between its ticks.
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

LIVE_ONLY_S = 6.0  # live view and analysis before the first cycle


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=3, help="auto-grasp cycles (0: live view and analysis only, 10 s)")
    ap.add_argument("--live-hz", type=float, default=10.0, help="the live views' grab rate (the application's)")
    ap.add_argument("--fast-sim", action="store_true",
                    help="the simulated rig unpaced: cycles back to back as fast as they compute, a harsher "
                         "load than a rig's (default, as the application: motion takes its time once the rig "
                         "is prepared)")
    ap.add_argument("--test", choices=("bond-shear", "tensile", "bending"),
                    help="run this force test from the Tests tab instead of plain auto-grasp cycles")
    ap.add_argument("--explain", action="store_true",
                    help="print where the UI thread was (its Python stack, sampled) during each gap over 50 ms")
    args = ap.parse_args()
    t_launch = time.perf_counter()
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401 (the 3D view's, imported by the window)

    from fibrobot_gui.app import quick_calibration
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession
    import_s = time.perf_counter() - _T0

    slow_events: list[tuple[float, str]] = []
    app = QApplication.instance() or (_timing_app(slow_events) if args.explain else QApplication([]))
    from fibrobot_gui.app import collect_on_ui_thread, freeze_what_start_made

    collector = collect_on_ui_thread()  # noqa: F841 (as the application does)
    tmp = tempfile.TemporaryDirectory()
    quick = quick_calibration()
    # calibrate first (the first start's one-off), then time a start as the operator sees it
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station

    data = DataDir(Path(tmp.name))
    from fibrobot_core.automation.force_tests import EXTRA_MANIPULATORS, MODE_OF_KIND

    mode = MODE_OF_KIND[args.test] if args.test else "dry-fiber"
    extra = EXTRA_MANIPULATORS.get(args.test, ()) if args.test else ()
    Station(mode, calibration_settings=quick, data=data, also_needs=extra).close()  # kept in data's store
    t_launch = time.perf_counter()
    session = RigSession(mode=mode, data=data, seed=101 if mode == "bond" else 400, live_hz=args.live_hz,
                         fast_sim=args.fast_sim, calibration_settings=quick)
    window = MainWindow(session, remember_layout=False)
    window.show()
    gaps: list[float] = []
    analysed_at: list[float] = []
    frames_at: list[float] = []
    counts = {"cycles": 0, "first_frame_s": None}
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

    def end():  # the measurement ends before the window closes (quit closes it)
        beat.stop()
        last[0] = None
        app.quit()
    explained: list[tuple[float, str]] = []
    if args.explain:
        _watch_gaps(clock, last, explained)
    t_start = [0.0]

    def start_test():
        window.results_tabs.setCurrentWidget(window.force_tests)
        window.force_tests.kind.setCurrentText(args.test)
        window.force_tests.start_button.click()

    class Driver(QObject):
        """Slots on the UI thread: the session's signals come from its worker thread."""

        @Slot(object)
        def opened(self, *_):
            freeze_what_start_made()  # as the application does
            session.live_analysis = True
            window.frame_latencies_s.clear()
            gaps.clear()
            clock.start()
            beat.start()
            t_start[0] = time.perf_counter()
            # live view and live analysis alone (their rates are measured here), then the cycles
            QTimer.singleShot(int(LIVE_ONLY_S * 1000), (start_test if args.test else window.controls.auto_button.click)
                              if args.cycles else end)

        @Slot(object)
        def finished(self, result):
            counts["cycles"] += 1
            print(f"cycle {counts['cycles']}: {result.outcome} {result.cause or ''}", flush=True)
            if counts["cycles"] < args.cycles:
                QTimer.singleShot(500, start_test if args.test else window.controls.auto_button.click)
            else:
                QTimer.singleShot(2000, end)

        @Slot(str)
        def error(self, message):
            print("error:", message, flush=True)
            if not gaps:
                app.quit()

        @Slot(list, object)
        def frame(self, *_):
            frames_at.append(time.perf_counter())
            if counts["first_frame_s"] is None:
                counts["first_frame_s"] = time.perf_counter() - t_launch

        @Slot(list, list, float)
        def analysed(self, *_):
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
    motion = "unpaced (--fast-sim)" if args.fast_sim else "paced to real time"
    tested = f" each with a {args.test} test and its live curve" if args.test else ""
    print(f"UI heartbeat over {wall:.0f} s (live view {args.live_hz:g} Hz on both cameras, live analysis, "
          f"{counts['cycles']} auto-grasp cycles{tested}, motion {motion}): gap median {np.median(g):.1f} ms, "
          f"p99 {np.percentile(g, 99):.1f} ms, max {g.max():.0f} ms; {np.mean(g > 50) * 100:.2f}% of gaps over 50 ms "
          f"(target: none)")
    if args.explain:
        _print_explained(explained, slow_events)
    lat = np.array(window.frame_latencies_s) * 1000

    def rate(times):  # per second, in the live-only phase after its first second
        t = [x - t_start[0] for x in times if 1.0 <= x - t_start[0] <= LIVE_ONLY_S]
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 2 else float("nan")
    print(f"live view (first {LIVE_ONLY_S:g} s, no cycle): {rate(frames_at):.1f} frame pairs shown /s (target >= 9; "
          f"the simulated cameras deliver 9 fps when paced, the timer asks {args.live_hz:g}); live analyses "
          f"{rate(analysed_at):.1f} /s per camera (both cameras each time, in parallel, beside the acquisition; "
          "target >= 4)")
    print(f"frame-to-screen latency (frame delivered to drawn): median {np.median(lat):.0f} ms, p90 "
          f"{np.percentile(lat, 90):.0f} ms (target: median <= 150 ms); start-up to the first live frame "
          f"{counts['first_frame_s']:.2f} s (target <= 5 s, compile caches warm), after {import_s:.2f} s of imports")


def _watch_gaps(clock, last, explained: list) -> None:
    """A sampling thread: while the heartbeat is more than 45 ms late, note the UI thread's stack
    (with the gap it belongs to: the time of the last beat)."""
    import threading
    import traceback

    ui = threading.main_thread().ident

    def watch():
        while True:
            time.sleep(0.005)
            beat_ms = last[0]
            if beat_ms is None:
                continue
            late = clock.elapsed() - beat_ms
            if late > 45:
                frame = sys._current_frames().get(ui)
                if frame is not None:
                    stack = traceback.extract_stack(frame)[-5:]
                    explained.append((beat_ms, late, " <- ".join(f"{Path(f.filename).name}:{f.lineno} {f.name}"
                                                                for f in reversed(stack))))
    threading.Thread(target=watch, daemon=True).start()


def _timing_app(slow_events: list):
    """A QApplication that notes every event the UI thread handles for more than 30 ms (its receiver
    and type)."""

    import threading

    class TimingApp(QApplication):
        def notify(self, receiver, event):  # noqa: N802 (Qt's name)
            if threading.current_thread() is not threading.main_thread():  # the worker's own events
                return super().notify(receiver, event)
            t = time.perf_counter()
            kind = event.type().name
            try:
                return super().notify(receiver, event)
            finally:
                ms = (time.perf_counter() - t) * 1000
                if ms > 30:
                    owner = receiver.parent() if kind == "Timer" else None  # whose timer
                    slow_events.append((ms, f"{type(receiver).__name__} {kind}"
                                            + (f" of {type(owner).__name__}" if owner is not None else "")))
    return TimingApp([])


def _print_explained(explained: list, slow_events: list) -> None:
    from collections import defaultdict

    by_kind = defaultdict(list)
    for ms, what in slow_events:
        by_kind[what].append(ms)
    print("events the UI thread handled for over 30 ms (count, median, max):")
    for what, ms in sorted(by_kind.items(), key=lambda kv: -len(kv[1]))[:15]:
        print(f"  {len(ms):4d}  {np.median(ms):5.0f} {max(ms):5.0f} ms  {what}")
    gaps = defaultdict(list)
    for beat_ms, late, stack in explained:
        gaps[beat_ms].append((late, stack))
    print("the longest gaps, with where the UI thread was (sampled every 5 ms once 45 ms late):")
    for beat_ms, samples in sorted(gaps.items(), key=lambda kv: -max(x for x, _ in kv[1]))[:12]:
        print(f"  at {beat_ms / 1000:6.2f} s: over {max(x for x, _ in samples):.0f} ms")
        for stack in dict.fromkeys(st for _, st in samples):
            print(f"      {stack}")


if __name__ == "__main__":
    main()
