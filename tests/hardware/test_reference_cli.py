"""A rig engineer's first commands on a powered-up rig (issue 16): ``rig-check`` says that the axes are
not referenced and what to run; ``fibrobot reference`` finds the marks over the controllers' own line (here
the simulator served over TCP on the wall clock, as a real MCS's Ethernet interface), and says each axis's
state, also as JSON; a calibration made before referencing is refused."""

from __future__ import annotations

import json

import pytest

from fibrobot_core.calibration.store import calibration_from_document, check_calibration
from fibrobot_core.cli import main
from fibrobot_core.clock import RealClock
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer
from tests.conftest import SAMPLE_IMAGE, write_real_profile


@pytest.fixture
def powered_up(tmp_path):
    servers = [McsTcpServer(default_unit(unit, RealClock())) for unit in (0, 1)]
    for s in servers:
        s.start_in_thread()
    yield write_real_profile(tmp_path, (servers[0].url, servers[1].url),
                             f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"'), servers
    for s in servers:
        s.shutdown()
        s.server_close()


def test_rig_check_says_to_reference_and_reference_makes_the_positions_known(powered_up, tmp_path, capsys):
    profile, servers = powered_up
    assert main(["rig-check", "--rig", str(profile)]) == 0
    out = capsys.readouterr().out
    assert "NOT REFERENCED" in out and "to do: 15 axes are not referenced" in out
    assert f"fibrobot reference --rig {profile}" in out
    assert "keep-alive 2000 ms" in out
    report = tmp_path / "ref.json"
    assert main(["reference", "--rig", str(profile), "--axes", "N", "--json", str(report)]) == 0
    err = capsys.readouterr().err
    assert "keep-out zones cannot be checked" in err and "[1/2] referencing N.z" in err
    axes = json.loads(report.read_text())["axes"]
    assert all(axes[f"N.{a}"]["referenced"] for a in "xyz")
    assert axes["N.x"]["position_um"] == pytest.approx(0.0, abs=0.01)  # the mark reads 0
    assert not axes["S.x"]["referenced"] and "position_deg" in axes["rotary"]
    assert all(servers[0].simulator.channels[k].referenced for k in range(3))  # the controller knows them now
    assert servers[0].simulator.keep_alive_ms == 0  # a command that closes on purpose switches the watchdog off


def test_a_bad_axes_list_is_refused_naming_it(powered_up, capsys):
    profile, _servers = powered_up
    assert main(["reference", "--rig", str(profile), "--axes", "N.q"]) == 2
    assert "'N.q' is neither a manipulator" in capsys.readouterr().err


def test_a_calibration_made_before_referencing_is_refused(stereo_calibration):
    doc = json.loads(sorted(stereo_calibration.glob("*N*.json"))[0].read_text())
    assert doc["referenced"] is True  # made by the station on referenced axes
    doc["referenced"] = False
    problems = check_calibration(calibration_from_document(doc), zoom=None, profile_name=None)
    assert any("before N's axes were referenced" in p and "fibrobot reference" in p for p in problems)
    doc["referenced"] = True
    assert not any("referenced" in p for p in check_calibration(calibration_from_document(doc), zoom=None,
                                                                   profile_name=None))
    del doc["referenced"]  # a file of an earlier version: made on referenced axes (nothing moved otherwise)
    assert not any("referenced" in p for p in check_calibration(calibration_from_document(doc), zoom=None,
                                                                   profile_name=None))

