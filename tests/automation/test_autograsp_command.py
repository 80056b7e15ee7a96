"""fibrobot autograsp / record / replay, and a run killed with kill -9 in the middle of a sequence."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
import tifffile

from fibrobot_core.cli import main

KEYS = {"schema_version", "mode", "trials", "scenes", "graspable_fraction", "success_rate", "successes", "failures",
        "mean_cycle_s", "mean_compute_s", "cycles"}


def test_autograsp_writes_its_report_run_folder_and_record(top_calibration, tmp_path, capsys):
    out = tmp_path / "report.json"
    assert main(["autograsp", "--sim", "--mode", "wet", "--trials", "2", "--seed", "320", "--calibration",
                 str(top_calibration), "--run-dir", str(tmp_path / "runs"), "--json", str(out)]) == 0
    report = json.loads(out.read_text(encoding="utf-8"))
    assert KEYS <= set(report) and report["schema_version"] == 1 and report["mode"] == "wet"
    assert len(report["cycles"]) == 2 and report["successes"] == sum(c["outcome"] == "success"
                                                                     for c in report["cycles"])
    assert report["success_rate"] == report["successes"] / 2 and 0 < report["graspable_fraction"] <= 1
    assert set(report["cycles"][0]) == {"seed", "outcome", "cause", "cycle_s", "compute_s"}
    folder = tmp_path / "runs" / os.path.basename(report["run_folder"])
    for name in ("run.json", "params.json", "rig_profile.toml", "events.jsonl", "cycles.jsonl"):
        assert (folder / name).is_file(), name
    assert sorted(p.name for p in (folder / "calibrations").iterdir()) == ["N.json", "S.json"]
    frame = sorted((folder / "frames").glob("c0001_01_detect_camera-1.tiff"))[0]
    with tifffile.TiffFile(frame) as tif:
        meta = json.loads(tif.pages[0].description)
        assert tif.pages[0].shape == (2056, 2452)
    assert {"exposure_us", "zoom", "positions", "time_s", "wall_time", "decision"} <= set(meta)
    assert "rotary" in meta["positions"] and "N.x" in meta["positions"]
    capsys.readouterr()
    summary = ["record", "summary", str(tmp_path / "runs" / "record.sqlite"), "--json", str(tmp_path / "s.json")]
    assert main(summary) == 0
    assert json.loads((tmp_path / "s.json").read_text())["attempted"] == 2
    assert "2 attempted" in capsys.readouterr().out  # for a person on the terminal
    assert main(["record", "export", str(tmp_path / "runs" / "record.sqlite"), "--csv", str(tmp_path / "r.csv")]) == 0
    assert len((tmp_path / "r.csv").read_text(encoding="utf-8").splitlines()) == 3
    assert main(["replay", str(folder)]) == 0  # the decisions come out the same offline
    assert "2 of 2 decisions replayed the same" in capsys.readouterr().err


def test_autograsp_without_sim_or_with_a_real_rig_is_refused(tmp_path, capsys):
    assert main(["autograsp", "--mode", "wet", "--trials", "1", "--run-dir", str(tmp_path)]) == 2
    assert "--sim" in capsys.readouterr().err
    real = tmp_path / "real.toml"
    real.write_text('name = "lab"\nlayout = "top"\n[[controllers]]\nname = "mcs0"\nurl = "/dev/ttyUSB7"\n'
                    '[[cameras]]\nname = "top"\nsource = "replay"\npath = "x"\n', encoding="utf-8")
    assert main(["autograsp", "--sim", "--rig", str(real), "--mode", "wet", "--trials", "1",
                 "--run-dir", str(tmp_path)]) == 2
    assert "simulated rig only" in capsys.readouterr().err


@pytest.mark.skipif(sys.platform == "win32", reason="kill -9 is POSIX")
def test_a_run_killed_mid_sequence_keeps_its_record_and_folder(top_calibration, tmp_path, spawn):
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "fibrobot_core.cli", "autograsp", "--sim", "--mode", "wet", "--trials", "100",
           "--calibration", str(top_calibration), "--run-dir", str(runs), "--seed", "330"]
    proc = spawn(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                 env={**os.environ, "PYTHONPATH": os.getcwd()})
    db = runs / "record.sqlite"
    deadline = time.monotonic() + 120
    rows = 0
    while time.monotonic() < deadline and rows < 3:
        time.sleep(0.2)
        if db.exists():
            try:
                with sqlite3.connect(db) as c:
                    rows = c.execute("SELECT COUNT(*) FROM handled").fetchone()[0]
            except sqlite3.OperationalError:
                rows = 0
    time.sleep(0.7)  # into the next sequence
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert rows >= 3
    from fibrobot_core.automation.record import MeasurementRecord

    record = MeasurementRecord(db)
    assert record.integrity_ok()
    n = record.db.execute("SELECT COUNT(*) FROM handled").fetchone()[0]
    record.close()
    (folder,) = [p for p in runs.iterdir() if p.is_dir()]
    lines = [json.loads(line) for line in (folder / "cycles.jsonl").read_text(encoding="utf-8").splitlines()]
    handled = [c for c in lines if c["outcome"] != "nothing"]  # scenes with nothing graspable are not records
    assert n >= rows and n >= len(handled) - 1  # a cycle's result line is written just before its record row
    events = (folder / "events.jsonl").read_text(encoding="utf-8").splitlines()
    for line in events[:-1]:  # only the very last line may be cut short by the kill
        json.loads(line)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT is POSIX")
def test_ctrl_c_stops_the_rig_writes_the_report_and_exits_130(stereo_calibration, tmp_path, spawn):
    """The command line's STOP ALL: the cycle in progress ends in the safe state (said), the report holds
    what was done, exit status 130 -- no traceback."""
    out = tmp_path / "report.json"
    cmd = [sys.executable, "-m", "fibrobot_core.cli", "autograsp", "--sim", "--mode", "dry-fiber", "--trials", "50",
           "--realtime", "--calibration", str(stereo_calibration), "--run-dir", str(tmp_path / "runs"),
           "--json", str(out)]
    proc = spawn(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                 env={**os.environ, "PYTHONPATH": os.getcwd()})
    lines = []
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:  # one cycle done, the next under way (the rig moving in real time)
        line = proc.stderr.readline()
        lines.append(line)
        if line.startswith("scene ") or not line:
            break
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    err = proc.stderr.read()
    assert proc.wait(60) == 130, "".join(lines) + err
    assert "Traceback" not in err
    assert "Ctrl-C pressed" in err and "safe state" in err
    report = json.loads(out.read_text(encoding="utf-8"))
    assert report["stopped"] == "Ctrl-C pressed"
    assert 1 <= len(report["cycles"]) < 50
    assert report["cycles"][-1]["outcome"] in ("aborted", "success", "failure")
