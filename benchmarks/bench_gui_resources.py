"""The application's resources over a long session (issue 18): idle CPU with the live view on
(target <= 15% of one core), and memory (RSS) growth through live view, live analysis and
auto-grasp cycles (target <= 50 MB from minute 5 to minute 65).

    QT_QPA_PLATFORM=offscreen python benchmarks/bench_gui_resources.py idle [--seconds 60] [--profile]
    QT_QPA_PLATFORM=offscreen python benchmarks/bench_gui_resources.py soak [--minutes 12] [--warm-minutes 2]

``idle``: the main window on the simulated rig, both camera views live (the application's 10 Hz),
nothing else; the process's CPU time over ``--seconds``, split by thread (Linux: /proc), and with
``--profile`` where the rig's worker thread and the UI thread spend it (cProfile, top functions).

``soak``: live view, live analysis and auto-grasp cycles back to back (their motion on the
simulated clock, unpaced, so an hour's cycles take minutes), the RSS sampled every 10 s; after
``--warm-minutes`` (the start's one-off allocations, the caches filling) its trend is fitted and
charged to the cycles (an hour at a cycle a minute: 60 of them); ``--live-only``: the live view and
live analysis alone, charged to the minutes.  ``--clear-sim-logs`` clears the simulated
controllers' command logs (unbounded in the simulator) at every sample: the application's own.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from PySide6.QtCore import QEventLoop, QObject, QTimer, Slot  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


NAMES: dict[int, str] = {}  # native thread id -> name (Python's threads, the rig's worker)


def thread_cpu_s() -> dict[str, float]:
    """CPU seconds (user + system) of each of this process's threads, by name (same names summed;
    a thread Python does not know: "other (Qt, VTK, numba)")."""
    names = {t.native_id: t.name.rstrip("0123456789_-") for t in threading.enumerate()}
    names[threading.main_thread().native_id] = "UI (main)"
    names.update(NAMES)
    out: dict[str, float] = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat", encoding="ascii") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        seconds = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime
        key = names.get(int(tid), "other (Qt, VTK, numba)")
        out[key] = out.get(key, 0.0) + seconds
    return out


def open_window(args):
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station
    from fibrobot_gui.app import collect_on_ui_thread, freeze_what_start_made, quick_calibration
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    app = QApplication.instance() or QApplication([])
    collector = collect_on_ui_thread()
    tmp = tempfile.TemporaryDirectory()
    data = DataDir(Path(tmp.name))
    Station("dry-fiber", calibration_settings=quick_calibration(), data=data).close()  # calibrated first
    session = RigSession(mode="dry-fiber", data=data, seed=418, live_hz=10.0, fast_sim=args.fast_sim,
                         calibration_settings=quick_calibration())
    window = MainWindow(session, remember_layout=False)
    window.show()
    opened = threading.Event()

    class Opened(QObject):
        @Slot(object)
        def opened(self, *_):
            freeze_what_start_made()
            opened.set()
        @Slot(str)
        def error(self, text):
            print(f"error: {text}", flush=True)
    o = Opened()
    session.opened.connect(o.opened)
    session.error.connect(o.error)
    session.start()
    deadline = time.monotonic() + 300
    while not opened.is_set():
        if time.monotonic() > deadline:
            sys.exit("the rig did not open within 5 minutes")
        app.processEvents()
        time.sleep(0.01)
    session.call(lambda: NAMES.update({threading.get_native_id(): "rig worker (live frames)"}), "naming")
    return app, window, session, (tmp, collector, o)


def pump(app, seconds: float) -> None:
    """The event loop as the application runs it, for ``seconds`` (a loop of its own: the
    application's quit would close the window)."""
    loop = QEventLoop()
    QTimer.singleShot(int(seconds * 1000), loop.quit)
    loop.exec()


def idle(args) -> None:
    app, window, session, keep = open_window(args)
    pump(app, 5.0)  # the first frames, the positions
    profilers = []
    if args.profile:
        import cProfile

        ui = cProfile.Profile()
        worker = cProfile.Profile()
        grab = session._grab

        def profiled_grab():
            worker.enable()
            try:
                grab()
            finally:
                worker.disable()
        session.worker.timer.timeout.disconnect()
        session.worker.timer.timeout.connect(profiled_grab)
        profilers = [("UI thread", ui), ("rig worker (live frames)", worker)]
        ui.enable()
    renders0 = window.view3d.renders
    cpu0, wall0, by0 = time.process_time(), time.perf_counter(), thread_cpu_s()
    shown = [0]

    class Count(QObject):
        @Slot(list, object)
        def frame(self, *_):
            shown[0] += 1
    c = Count()
    session.frames.connect(c.frame)
    pump(app, args.seconds)
    if args.profile:
        profilers[0][1].disable()
    cpu, wall, by = time.process_time() - cpu0, time.perf_counter() - wall0, thread_cpu_s()
    print(f"idle with the live view on, {wall:.0f} s: {100 * cpu / wall:.1f}% of one core "
          f"(target <= 15%), {shown[0] / wall:.1f} frame pairs shown /s, the 3D view drawn "
          f"{window.view3d.renders - renders0} times")
    for name, s in sorted(((n, by.get(n, 0.0) - by0.get(n, 0.0)) for n in by), key=lambda x: -x[1]):
        if s / wall >= 0.005:
            print(f"  thread {name}: {100 * s / wall:.1f}%")
    for title, prof in profilers:
        import io
        import pstats

        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(12)
        print(f"-- {title}: top functions by own time --")
        print("\n".join(line for line in out.getvalue().splitlines()[6:30] if line.strip()))
    window.close()


def sim_log_entries(session, clear: bool = False) -> int:
    """The simulated controllers' command logs (every line received, when, and its reply: unbounded
    in the simulator, the record issue's to bound), their entries in all; cleared if asked, so the
    figure is the application's own."""
    n = 0
    for unit in session.station.bench.simulation.devices.units.values():
        with unit._lock:
            for name in ("received", "received_at", "log"):
                entries = getattr(unit, name, None)
                if entries is not None:
                    n += len(entries)
                    if clear:
                        entries.clear()
    return n


def soak(args) -> None:
    app, window, session, keep = open_window(args)
    session.live_analysis = True
    counts = {"cycles": 0, "frames": 0}
    samples: list[tuple[float, float, int, int]] = []  # wall s, RSS MB, cycles, frames
    t0 = time.perf_counter()

    class Driver(QObject):
        @Slot(object)
        def finished(self, result):
            counts["cycles"] += 1
            QTimer.singleShot(200, window.controls.auto_button.click)  # the next at once

        @Slot(list, object)
        def frame(self, *_):
            counts["frames"] += 1

        @Slot()
        def sample(self):
            logged = sim_log_entries(session, clear=args.clear_sim_logs)
            samples.append((time.perf_counter() - t0, rss_mb(), counts["cycles"], counts["frames"]))
            s = samples[-1]
            print(f"{s[0] / 60:5.1f} min  RSS {s[1]:7.1f} MB  cycles {s[2]:4d}  frames {s[3]:6d}  "
                  f"simulated controllers' command logs {logged} entries"
                  + (" (cleared)" if args.clear_sim_logs else ""), flush=True)
    d = Driver()
    snapshots = []
    if args.tracemalloc:
        import tracemalloc

        tracemalloc.start(6)
        QTimer.singleShot(int(args.warm_minutes * 60000), lambda: snapshots.append(tracemalloc.take_snapshot()))
    session.finished.connect(d.finished)
    session.frames.connect(d.frame)
    sampler = QTimer()
    sampler.timeout.connect(d.sample)
    sampler.start(10000)
    d.sample()
    if not args.live_only:
        window.controls.auto_button.click()
    pump(app, args.minutes * 60.0)
    sampler.stop()
    if snapshots:
        import tracemalloc

        grown = tracemalloc.take_snapshot().compare_to(snapshots[0], "traceback")
        print("-- Python allocations grown since the warm-up, the largest (tracemalloc) --")
        for stat in grown[:12]:
            print(f"{stat.size_diff / 1e6:+8.2f} MB in {stat.count_diff:+7d} blocks")
            for line in stat.traceback.format()[-6:]:
                print("      " + line.strip())
    window.close()
    warm = [s for s in samples if s[0] >= args.warm_minutes * 60.0]
    if len(warm) < 3:
        print("too short to fit a growth")
        return
    t, rss, cyc, frm = (np.array(x, dtype=float) for x in zip(*warm))
    per_min = np.polyfit(t / 60.0, rss, 1)[0]  # the trend, robust to a collection's ups and downs
    minutes, d_cycles, d_frames = (t[-1] - t[0]) / 60.0, cyc[-1] - cyc[0], frm[-1] - frm[0]
    trend = per_min * minutes
    print(f"after {args.warm_minutes:g} min warm-up, over {minutes:.1f} min: RSS {rss[0]:.0f} -> {rss[-1]:.0f} MB "
          f"(trend {trend:+.1f} MB, {per_min:+.2f} MB/min), {d_cycles:.0f} cycles, {d_frames:.0f} frame pairs shown")
    if d_cycles:  # the cycles' pace (back to back) far above the live view's: the growth charged to them
        per_cycle = trend / d_cycles
        print(f"  {per_cycle * 1000:+.0f} kB per cycle; 60 cycles (an hour at a cycle a minute): "
              f"{per_cycle * 60:+.1f} MB")
    else:
        print(f"  {trend / max(d_frames, 1) * 1000:+.2f} kB per frame pair; an hour of live view: "
              f"{per_min * 60:+.1f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    i = sub.add_parser("idle", help="CPU with the live view on, nothing else")
    i.add_argument("--seconds", type=float, default=60.0)
    i.add_argument("--profile", action="store_true", help="cProfile the UI thread and the live frames' grabs")
    s = sub.add_parser("soak", help="RSS through live view, live analysis and cycles back to back")
    s.add_argument("--minutes", type=float, default=12.0)
    s.add_argument("--warm-minutes", type=float, default=2.0)
    s.add_argument("--live-only", action="store_true", help="live view and live analysis, no cycles")
    s.add_argument("--tracemalloc", action="store_true",
                   help="after the run, the Python allocations that grew most since the warm-up, with where")
    s.add_argument("--clear-sim-logs", action="store_true",
                   help="clear the simulated controllers' command logs at every sample (the application's "
                        "own growth, without the simulator's unbounded logs)")
    args = ap.parse_args()
    args.fast_sim = args.what == "soak"  # the idle rig is paced as the application's; the soak's cycles are not
    {"idle": idle, "soak": soak}[args.what](args)


if __name__ == "__main__":
    main()
