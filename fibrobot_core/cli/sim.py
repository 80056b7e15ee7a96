"""``fibrobot sim-scene`` (a generated scene on the simulated rig: each
camera's view and the ground truth) and ``fibrobot sim-serve`` (a simulated
MCS unit over TCP, as the controller's Ethernet interface)."""

from __future__ import annotations

import argparse
import signal
import threading

from fibrobot_core.cli.common import fail
from fibrobot_core.clock import RealClock
from fibrobot_core.errors import FibrobotError, ParameterError
from fibrobot_core.hardware.profile import load_profile
from fibrobot_core.sim.export import export_views
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer
from fibrobot_core.station.bench import open_bench


def run_sim_scene(args: argparse.Namespace) -> int:
    try:
        profile = load_profile(args.rig)
        if not profile.simulated:
            raise ParameterError(f"sim-scene needs a simulated rig profile; {profile.source} has real devices")
        bench = open_bench(profile, zoom=args.zoom, seed=args.seed)
        try:
            doc = export_views(bench.simulation, args.out, about={"seed": args.seed})
        finally:
            bench.close()
    except FibrobotError as exc:
        return fail(exc)
    views = ", ".join(v["image"] for v in doc["capture"]["views"])
    print(f"{len(doc['fibers'])} fibers, {len(doc['bonds'])} bonds, {len(doc['debris'])} debris particles at "
          f"{doc['capture']['zoom']:.2f}X ({doc['capture']['um_per_px']:.3f} µm/px): {views}, truth.json in {args.out}")
    return 0


def run_sim_serve(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C or SIGTERM (exit 0 either way: a service manager, or a test
    whose background shell ignores SIGINT, stops it with SIGTERM)."""
    try:
        server = McsTcpServer(default_unit(args.unit, RealClock()), port=args.port)
    except OSError as exc:
        return fail(f"cannot listen on 127.0.0.1:{args.port}: {exc.strerror or exc}")
    print(f"simulated MCS unit {args.unit} listening on {server.url} (Ctrl-C stops it)", flush=True)
    previous = None
    if threading.current_thread() is threading.main_thread():  # signal handlers live in the main thread
        # serve_forever returns once shut down; shutdown() waits for it, so it runs on its own thread
        previous = signal.signal(signal.SIGTERM, lambda _signum, _frame: threading.Thread(
            target=server.shutdown, name="sim-serve-stop", daemon=True).start())
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        server.server_close()
    print(f"simulated MCS unit {args.unit} stopped", flush=True)
    return 0
