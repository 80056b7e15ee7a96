"""The bench from a profile: simulated on a virtual or real clock, or real
devices (here: the controllers over TCP and replayed camera images)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from fibrobot_core.cli import main
from fibrobot_core.clock import RealClock, VirtualClock
from fibrobot_core.errors import ParameterError
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer
from fibrobot_core.station.bench import open_bench
from tests.conftest import SAMPLE_IMAGE, write_real_profile

RIGS = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"


def test_simulated_bench_runs_on_virtual_time():
    bench = open_bench()
    try:
        assert bench.simulated and isinstance(bench.clock, VirtualClock) and len(bench.cameras) == 2
        t0, wall0 = bench.clock.now(), time.perf_counter()
        for status in bench.rig.manipulators["N"].move_to_um((5000.0, 0.0, 0.0)):
            status.wait(30.0)
        assert bench.rig.manipulators["N"].position_um()[0] == pytest.approx(5000.0)
        assert bench.clock.now() - t0 >= 4.9  # 5 mm at 1 mm/s, accounted in simulated time
        assert time.perf_counter() - wall0 < 2.0  # ... but not waited for
    finally:
        bench.close()


def test_a_paced_simulated_bench_moves_in_wall_time_from_the_simulated_time_reached():
    bench = open_bench()
    try:
        n = bench.rig.manipulators["N"]
        for status in n.move_to_um((3000.0, 0.0, 0.0)):  # preparing: unpaced
            status.wait(30.0)
        reached = bench.clock.now()
        bench.clock.pace()
        assert not bench.virtual_time and bench.clock.paced
        t0, wall0 = bench.clock.now(), time.perf_counter()
        assert t0 == pytest.approx(reached, abs=0.05)  # simulated time goes on from where it was
        for status in n.move_to_um((3500.0, 0.0, 0.0)):
            status.wait(30.0)
        wall = time.perf_counter() - wall0
        assert n.position_um()[0] == pytest.approx(3500.0)
        assert 0.45 <= wall < 2.0  # 500 µm at 1 mm/s, waited for
        assert bench.clock.now() - t0 == pytest.approx(wall, abs=0.05)  # the clock follows the wall clock
    finally:
        bench.close()


def test_realtime_simulated_bench_uses_the_wall_clock():
    bench = open_bench(RIGS / "fibrobot1_sim.toml", realtime=True)
    try:
        assert isinstance(bench.clock, RealClock) and [c.name for c in bench.cameras] == ["top camera"]
    finally:
        bench.close()


@pytest.mark.slow  # servers over TCP, ~6 s
def test_real_profile_opens_controllers_over_tcp_and_replay_cameras(tmp_path, capsys):
    servers = [McsTcpServer(default_unit(unit, RealClock())) for unit in (0, 1)]
    for s in servers:
        s.start_in_thread()
    try:
        profile = write_real_profile(tmp_path, (servers[0].url, servers[1].url),
                                f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"')
        bench = open_bench(profile)
        try:
            assert not bench.simulated and isinstance(bench.clock, RealClock)
            assert len(bench.rig.positions()) == 15
            assert bench.cameras[0].grab().image.shape == (1028, 1228)  # the sample image
        finally:
            bench.close()
        assert main(["rig-check", "--rig", str(profile)]) == 0
        out = capsys.readouterr().out
        assert "real hardware" in out and "camera 'camera 2': 1228 x 1028 px" in out
        assert main(["rig-check", "--rig", str(profile), "--sim"]) == 2
        assert "--sim needs a simulated rig profile" in capsys.readouterr().err
        assert main(["rig-check", "--rig", str(profile), "--realtime"]) == 2
        assert "--realtime applies to the simulated rig only" in capsys.readouterr().err
    finally:
        for s in servers:
            s.shutdown()
            s.server_close()


def test_a_profile_mixing_simulated_and_real_devices_is_refused(tmp_path):
    profile = write_real_profile(tmp_path, ("socket://127.0.0.1:1", "socket://127.0.0.1:2"), 'source = "sim"')
    with pytest.raises(ParameterError, match="mixes simulated"):
        open_bench(profile)


def test_genicam_camera_without_its_package_or_producer_is_a_clear_error(tmp_path, capsys):
    servers = [McsTcpServer(default_unit(unit, RealClock())) for unit in (0, 1)]
    for s in servers:
        s.start_in_thread()
    try:
        profile = write_real_profile(tmp_path, (servers[0].url, servers[1].url),
                                'source = "genicam"\nserial = "50-0536900000"')
        head, _, tail = profile.read_text(encoding="utf-8").rpartition("50-0536900000")
        profile.write_text(f"{head}50-0536900001{tail}", encoding="utf-8")  # the second camera: a serial of its own
        assert main(["rig-check", "--rig", str(profile)]) == 3  # a device that cannot be used
        err = capsys.readouterr().err
        assert err.startswith("fibrobot: error: camera 1: ") and ("harvesters" in err or ".cti" in err)
        assert "Traceback" not in err
    finally:
        for s in servers:
            s.shutdown()
            s.server_close()
