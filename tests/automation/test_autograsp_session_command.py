"""``fibrobot autograsp --until-success N --max-attempts M`` (issue 20): a session on the sample on the
stage, on the simulated rig (``--sim``, or ``--rig`` naming a simulated profile, its controllers on
the in-process virtual port) and on a real rig's profile; its report, its exit statuses; the trials'
form and its flags as before."""

from __future__ import annotations

import dataclasses
import json

import pytest

from fibrobot_core.cli import main
from fibrobot_core.clock import RealClock
from fibrobot_core.sim.grasp_judge import JudgeParams
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer
from tests.conftest import ROOT, SAMPLE_IMAGE, write_real_profile

SIM_PROFILE = ROOT / "fibrobot_core" / "hardware" / "rigs" / "fibrobot2_sim.toml"
SESSION_KEYS = {"schema_version", "mode", "state", "reason", "paused_for", "goal_met", "until_success",
                "max_attempts", "successes", "attempted", "cycles", "attempts", "skipped", "rig", "simulated",
                "stopped", "run_folder", "record", "wall_s"}


def _session(tmp_path, calibration, *more) -> list[str]:
    return ["autograsp", *more, "--seed", "3", "--calibration", str(calibration), "--run-dir", str(tmp_path / "runs"),
            "--json", str(tmp_path / "session.json")]


def test_a_session_on_the_simulated_rig_ends_at_its_successes(stereo_calibration, tmp_path, capsys):
    assert main(_session(tmp_path, stereo_calibration, "--sim", "--until-success", "1", "--max-attempts", "3")) == 0
    report = json.loads((tmp_path / "session.json").read_text(encoding="utf-8"))
    assert set(report) == SESSION_KEYS and report["schema_version"] == 1 and report["mode"] == "dry-fiber"
    assert report["state"] == "ended" and report["goal_met"] and report["successes"] == 1
    assert report["until_success"] == 1 and report["max_attempts"] == 3 and report["simulated"]
    assert report["attempts"][-1]["outcome"] == "success" and report["stopped"] is None
    cycles = (tmp_path / "runs" / report["run_folder"].rsplit("/", 1)[-1] / "cycles.jsonl").read_text().splitlines()
    assert len(cycles) == report["cycles"]  # every cycle in the run folder
    err = capsys.readouterr().err
    assert "until 1 succeed, at most 3 attempts" in err and "session ended: goal met" in err


def test_a_session_whose_grasps_fail_skips_each_target_and_ends_without_its_goal(stereo_calibration, tmp_path,
                                                                                 capsys, monkeypatch):
    strict = JudgeParams.for_gripper
    monkeypatch.setattr(JudgeParams, "for_gripper", classmethod(
        lambda cls, gripper: dataclasses.replace(strict(gripper), max_angle_deg=0.0)))  # no fiber is held
    status = main(_session(tmp_path, stereo_calibration, "--rig", str(SIM_PROFILE), "--sim", "--until-success", "1",
                           "--max-attempts", "2"))
    assert status == 1  # it ran; its goal was not met
    report = json.loads((tmp_path / "session.json").read_text(encoding="utf-8"))
    assert report["state"] == "ended" and not report["goal_met"] and report["rig"] == "Fibrobot II (simulated)"
    assert report["reason"] == "2 attempts made (at most 2), 0 succeeded"
    assert [a["skipped"] for a in report["attempts"]] == [True, True] and len(report["skipped"]) == 2
    assert all("did not come up" in s["cause"] for s in report["skipped"])
    assert "skipped for the rest of this sample" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "said"), [
    (["--sim", "--until-success", "1", "--trials", "2"], "two forms"),
    (["--sim"], "--until-success N and/or --max-attempts M"),
    (["--sim", "--trials", "1"], "needs --mode with its form"),
    (["--rig", str(SIM_PROFILE), "--until-success", "1"], "add --sim"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else "")
def test_a_session_asked_wrongly_is_refused_in_one_line(argv, said, tmp_path, capsys):
    assert main(["autograsp", *argv, "--run-dir", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert said in err[-1]
    assert not (tmp_path / "runs").exists() or not list((tmp_path / "runs").glob("2*"))  # no run begun


@pytest.mark.slow  # the controllers served over TCP on the wall clock
def test_a_session_opens_a_real_rig_and_refuses_before_moving_without_its_calibrations(tmp_path, capsys):
    servers = [McsTcpServer(default_unit(unit, RealClock())) for unit in (0, 1)]
    for s in servers:
        s.start_in_thread()
    try:
        profile = write_real_profile(tmp_path, (servers[0].url, servers[1].url),
                                     f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"')
        assert main(["autograsp", "--rig", str(profile), "--sim", "--until-success", "1"]) == 2
        assert "--sim needs a simulated rig profile" in capsys.readouterr().err
        received = [len(s.simulator.received) for s in servers]
        assert main(["autograsp", "--rig", str(profile), "--until-success", "1", "--data-dir",
                     str(tmp_path / "data")]) == 2
        err = capsys.readouterr().err
        assert "no calibration of N, S at zoom 2" in err and "fibrobot calibrate" in err
        assert all(len(s.simulator.received) > n for s, n in zip(servers, received))  # the rig was opened...
        for s in servers:  # ...and nothing moved
            assert not [line for line in s.simulator.received if line.startswith((b":MPA", b":MAA", b":MPR"))]
    finally:
        for s in servers:
            s.shutdown()
            s.server_close()


def test_a_sessions_exit_status_says_how_it_ended(capsys):
    from fibrobot_core.cli.automation import session_status

    ended = {"state": "ended", "goal_met": True, "until_success": 2, "paused_for": None, "reason": "goal met",
             "attempted": 3, "stopped": None}
    assert session_status(ended) == 0
    assert session_status({**ended, "goal_met": False}) == 1  # its successes not reached
    assert session_status({**ended, "goal_met": False, "until_success": None}) == 0  # only --max-attempts
    paused = {**ended, "state": "paused", "goal_met": False, "reason": "a fault needs a person: N: no reply"}
    assert session_status({**paused, "paused_for": "fault"}) == 3
    assert "a fault needs a person" in capsys.readouterr().err
    assert session_status({**paused, "paused_for": "refused"}) == 1
    assert session_status({**paused, "paused_for": "stopped", "stopped": "Ctrl-C pressed"}) == 130
    assert "stopped (Ctrl-C pressed) after 3 attempts" in capsys.readouterr().err
