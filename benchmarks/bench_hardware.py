"""The MCS driver against the simulated controller units over TCP loopback.

    python benchmarks/bench_hardware.py

Prints the rate of full status + position polls of all 15 channels (unit 0:
9 manipulator channels, unit 1: 3 grippers, XY stage, rotary stage; each
unit on its own TCP server and connection, polled one after the other), and
the stop-all latency from the call to the first stop command on the wire
while three threads keep polling.
"""

from __future__ import annotations

import statistics
import threading
import time

from fibrobot_core.clock import RealClock
from fibrobot_core.hardware.mcs import McsController
from fibrobot_core.hardware.transport import LineTransport
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer


def poll_rate_hz(controllers: list[McsController], channels: list[list[int]], rounds: int) -> float:
    """Full polls of every channel of every controller per second."""
    t0 = time.perf_counter()
    for _ in range(rounds):
        for ctl, chs in zip(controllers, channels):
            ctl.poll(chs)
    return rounds / (time.perf_counter() - t0)


def main() -> None:
    servers, controllers = [], []
    for unit in (0, 1):
        server = McsTcpServer(default_unit(unit, RealClock()))
        server.start_in_thread()
        ctl = McsController(LineTransport(server.url, timeout_s=1.0))
        ctl.connect()
        servers.append(server)
        controllers.append(ctl)
    channels = [list(range(c.n_channels)) for c in controllers]
    n = sum(len(c) for c in channels)
    poll_rate_hz(controllers, channels, 20)  # warm up
    rate = poll_rate_hz(controllers, channels, 300)
    print(f"poll of status + position of all {n} channels over TCP loopback: {rate:.0f} Hz (target >= 50 Hz)")

    ctl, sim = controllers[0], servers[0].simulator
    running = True

    def poll_loop():
        while running:
            ctl.poll(channels[0])

    threads = [threading.Thread(target=poll_loop) for _ in range(3)]
    for t in threads:
        t.start()
    latencies = []
    for _ in range(30):
        time.sleep(0.01)
        mark = len(sim.received)
        t_call = time.monotonic()
        ctl.stop_all()
        first = next(i for i in range(mark, len(sim.received)) if sim.received[i].startswith(b":S"))
        latencies.append(sim.received_at[first] - t_call)
    running = False
    for t in threads:
        t.join()
    print(f"stop-all latency, call to first stop on the wire, 3 threads polling: median "
          f"{1000 * statistics.median(latencies):.2f} ms, max {1000 * max(latencies):.2f} ms (target <= 20 ms)")
    for s in servers:
        s.shutdown()
        s.server_close()
    serial_line(115200)
    cameras_while_polling()


def serial_line(baud: int) -> None:
    """The same 15-channel poll over simulated RS-232 lines (one per unit), against
    what the byte rate allows: each unit's replies back to back after its first
    command has arrived."""
    from fibrobot_core.sim.protocol_mcssim import register

    controllers, sims = [], []
    for unit in (0, 1):
        sim = default_unit(unit, RealClock())
        ctl = McsController(LineTransport(register(f"line{unit}", sim) + f"?baud={baud}", timeout_s=1.0))
        ctl.connect()
        controllers.append(ctl)
        sims.append(sim)
    channels = [list(range(c.n_channels)) for c in controllers]
    for ctl, chs in zip(controllers, channels):
        ctl.poll(chs)
    ideal_s = 0.0
    for sim in sims:
        mark = len(sim.log)
        controllers[sims.index(sim)].poll(channels[sims.index(sim)])
        exchange = sim.log[mark:]
        ideal_s += (len(exchange[0][0]) + sum(len(r or b"") for _c, r in exchange)) * 10.0 / baud
    rate = poll_rate_hz(controllers, channels, 40)
    allowed = 1.0 / ideal_s
    print(f"poll of all 15 channels over simulated {baud}-baud serial lines: {rate:.1f} Hz; the byte rate "
          f"allows {allowed:.1f} Hz: {100 * rate / allowed:.0f}% of it (target: within 20%)")



def cameras_while_polling(seconds: float = 4.0) -> None:
    """The simulated Fibrobot II's two tilted cameras at full resolution
    (dry scene with bonds and debris, zoom and focus read from the Navitar
    driver each frame), each in its acquisition thread, paced at 9 fps,
    while the 15 channels are polled at 50 Hz (the workers' rate while
    stages move)."""
    from fibrobot_core.hardware.cameras import AcquisitionWorker
    from fibrobot_core.station.bench import open_bench

    bench = open_bench(realtime=True, zoom=2.0, seed=5)
    rig = bench.rig
    for pacing_s, label in ((1 / 9, "paced at the camera's 9 fps"), (0.0, "unpaced: as fast as they render")):
        for cam in bench.cameras:
            cam.frame_interval_s = pacing_s
        workers = [AcquisitionWorker(cam) for cam in bench.cameras]
        stamps: dict[str, list[float]] = {w.camera.name: [] for w in workers}
        for w in workers:
            w.frame_ready.connect(lambda f, stamps=stamps: stamps[f.camera].append(f.timestamp_s))
            w.start()
        polls = 0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            rig.positions()
            polls += 1
            time.sleep(max(0.0, t0 + polls * 0.02 - time.perf_counter()))
        elapsed = time.perf_counter() - t0
        for w in workers:
            w.stop()
        rates = ", ".join(f"{name} {(len(ts) - 1) / (ts[-1] - ts[0]):.1f} fps" for name, ts in stamps.items())
        print(f"two simulated 2452 x 2056 tilted cameras, {label}, while polling all 15 channels at "
              f"{polls / elapsed:.0f} Hz: {rates} (target >= 9 fps each)")
    bench.close()


if __name__ == "__main__":
    main()
