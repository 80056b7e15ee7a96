"""The force tests run after a grasp on the simulated rig: the bond-shear test measures the bond's shear
strength the simulator drew (its own physics, never read by the measurement), names the failure from the
curve and the re-imaging, keeps its curve in the run folder and its row in the record; the tensile test
stops short of its sensor's range; a stop during a test ends it in the safe state with its curve so far kept."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from fibrobot_core.automation.force_tests import BondShearParams, ForceTest, TensileParams
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.automation.test_curves import read_curve
from fibrobot_core.errors import BadInputError


def test_a_bond_shear_test_reads_the_bonds_strength_within_two_percent_and_names_what_broke(bond_rig, tmp_path):
    run = RunFolder(tmp_path, "bond")
    run.write_sample_metadata({"pulp": "softwood kraft"})
    bond_rig.use_run(run)
    bond_rig.new_sample(101)
    result = bond_rig.cycle(101, test=ForceTest("bond-shear"))
    assert result.outcome == "success", result.cause
    test = result.test
    truth = test["truth"]
    assert truth["failure_mode"] == "bond broke"  # the simulator's account: its drawn shear strength was reached
    assert test["failure_mode"] == "bond broke" and test["strength_role"] == "value"
    assert test["peak_force_uN"] == pytest.approx(truth["peak_force_uN"], rel=0.02)
    assert result.break_force_mN == pytest.approx(test["peak_force_uN"] / 1000, abs=1e-4)  # measured, not drawn
    assert test["rate_hz"] >= 99.0 and test["max_skew_ms"] <= 5.0
    # the curve: a baseline at rest, the load rising, the drop
    columns, attrs = read_curve(run.folder / test["curve_file"])
    f, d = columns["force_uN"], columns["displacement_um"]
    assert abs(np.median(f[:20])) < 20.0  # tared with nothing in the jaws
    assert f.max() == pytest.approx(test["peak_force_uN"], rel=0.01) and f[-1] < 0.1 * f.max()
    assert np.all(np.diff(d) >= -0.05) and "sensor_uN" in columns  # the sensor's own reading kept beside
    # W travelled along the pull's line, not at 45° until its shorter leg was done: one direction throughout
    step = np.column_stack([np.diff(columns["W.x_um"]), np.diff(columns["W.y_um"])])
    moving = np.linalg.norm(step, axis=1) > 1e-3
    path = np.column_stack([columns["W.x_um"], columns["W.y_um"]])[1:][moving]
    total = path[-1] - path[0]
    off_axis = np.degrees(np.arccos(-total[1] / np.linalg.norm(total)))  # from W's -y, as the test reports its pull
    across = (path - path[0]) @ np.array([total[1], -total[0]]) / np.linalg.norm(total)
    assert moving.sum() > 20 and test["pull_off_axis_deg"] > 5.0
    assert abs(off_axis - test["pull_off_axis_deg"]) < 3.0 and np.abs(across).max() < 0.01, (off_axis, across)
    assert attrs["metadata"] == {"pulp": "softwood kraft"}
    (row,) = run.record.tests()
    assert row["failure_mode"] == "bond broke" and row["curve_file"] == test["curve_file"]
    run.close()


def test_a_tensile_test_stops_short_of_its_sensors_range_and_says_nothing_broke(dry_rig, monkeypatch):
    sensor = dry_rig.rig.force_sensor_on("S")
    monkeypatch.setattr(sensor, "range_uN", 20_000.0)  # a sensor too small for this fiber
    dry_rig.new_sample(200)
    result = dry_rig.cycle(200, test=ForceTest("tensile", TensileParams(strain_rate_per_s=0.02)))
    assert result.outcome == "success", result.cause
    t = result.test
    assert "near its range" in t["ended"] and t["failure_mode"] == "nothing broke within the limit"
    assert t["peak_force_uN"] < 20_000.0 and t["strength_role"] == "censored"
    assert t["truth"]["failure_mode"] == "nothing broke within the limit"
    assert t["span_um"] == pytest.approx(t["truth"]["length_um"], rel=0.05)  # the free span from the 3D fiber


def test_stop_all_during_a_test_stops_the_pull_and_keeps_its_curve_so_far(bond_rig, tmp_path):
    """STOP ALL while the test samples (the pull under way): the cycle ends aborted in the safe state, W stays
    where the stop caught it, and every sample taken until then is in the run folder's curve file and the
    record, the test marked stopped and left out of the statistics."""
    run = RunFolder(tmp_path, "bond")
    bond_rig.use_run(run)
    bond_rig.new_sample(101)
    test = ForceTest("bond-shear", BondShearParams(speed_um_s=1.0))
    sensor = bond_rig.rig.force_sensor_on("W")
    reads = [0]
    real_read = sensor.read

    def read():
        reads[0] += 1
        if reads[0] == 120:  # well into the pull (after the 0.3 s baseline at 100 Hz)
            stop = threading.Thread(target=bond_rig.stop_all, args=("operator's STOP ALL",))
            stop.start()
            stop.join()
        return real_read()

    sensor.read = read
    result = bond_rig.cycle(101, test=test)
    assert result.outcome == "aborted" and "STOP ALL" in result.cause
    assert result.safe_state == []  # every axis stopped, the tips raised
    t = result.test
    assert t["interrupted"] == "stopped: operator's STOP ALL" and "stopped" in t["ended"]
    assert t["failure_mode"] == "unclear" and t["strength_role"] == "excluded" and t["samples"] == reads[0] == 120
    columns, _attrs = read_curve(run.folder / t["curve_file"])
    assert len(columns["t_s"]) == 120 and np.all(np.isfinite(columns["force_uN"]))
    w = bond_rig.rig.manipulators["W"].position_um()
    # W's pull went no further than where the stop caught it (the safe state raises the tips only)
    assert w[0] == pytest.approx(columns["W.x_um"][-1], abs=0.05) and w[1] == pytest.approx(columns["W.y_um"][-1],
                                                                                             abs=0.05)
    (row,) = run.record.tests()
    assert row["curve_file"] == t["curve_file"] and row["failure_mode"] == "unclear" and "stopped" in row["ended"]
    run.close()


def test_a_test_of_the_wrong_mode_is_refused_before_anything_moves(bond_rig):
    with pytest.raises(BadInputError, match="tensile test runs in the dry-fiber mode"):
        bond_rig.cycle(1, test=ForceTest("tensile"))
    with pytest.raises(BadInputError, match="test kind must be one of"):
        ForceTest("peel")


def test_a_tensile_break_is_located_from_the_pieces_in_the_views_after_it(dry_rig):
    """The simulator breaks the fiber at a place of its own drawing; S carries its piece clear, the jaws lay
    the pieces down, and the views after show where the break was (not the simulator's account)."""
    dry_rig.check_sensors()  # (the grippers' give measured: subtracted from the curve, for the strain)
    dry_rig.new_sample(201)
    result = dry_rig.cycle(201, test=ForceTest("tensile"))
    assert result.outcome == "success", result.cause  # the pieces lifted again: the cycle's verify sees it up
    t = result.test
    assert t["truth"]["failure_mode"] == "fiber broke" and t["failure_mode"] == "fiber broke"
    assert t["strength_role"] == "value"
    assert t["break"]["explained"] > 0.9
    assert t["break"]["distance_from_jaw_um"] == pytest.approx(t["truth"]["break_distance_from_jaw_um"], abs=25.0)
    assert t["peak_force_uN"] == pytest.approx(t["truth"]["peak_force_uN"], rel=0.02)
    # strain over the free span; the strength as a stress over the cross-section assumed from the measured width
    assert t["strain_at_break"] == pytest.approx(t["truth"]["strain_at_break"], rel=0.15)
    assert t["stress_MPa"] == pytest.approx(t["peak_force_uN"] / (0.2 * t["width_um"] ** 2), rel=1e-3)
    assert "ribbon" in t["cross_section"] and t["truth"]["stress_MPa"] > 0  # (its error: benchmarks.md)


def test_a_tensile_test_is_not_run_on_a_fiber_one_jaw_did_not_hold(dry_rig, monkeypatch):
    """S's jaws met the fiber but the simulator's judge says they do not hold it (as a jaw closed 31° askew):
    the fiber stays on the glass, so there is no specimen to pull; the test is not run (it would pull on nothing
    and be scored against the simulator's 'nothing loaded') and the cycle fails saying why."""
    from dataclasses import replace

    import fibrobot_core.sim.handling as handling
    from fibrobot_core.sim.mounts import MOUNTS

    real = handling.judge_grasp

    def s_does_not_hold(scene, cmd, params):
        verdict = real(scene, cmd, params)
        if cmd.closing_deg == MOUNTS["S"].heading_deg and verdict.holds:
            return replace(verdict, holds=False, failed="angle")
        return verdict

    monkeypatch.setattr(handling, "judge_grasp", s_does_not_hold)
    dry_rig.new_sample(201)
    test = ForceTest("tensile")
    result = dry_rig.cycle(201, test=test)
    assert result.outcome == "failure" and "did not come up" in result.cause and "S: angle" in result.cause
    assert test.result is None and result.test is None  # not a test: nothing was held to pull


def test_a_bending_test_reads_the_fibers_bending_stiffness_within_ten_percent(dry_rig):
    """S draws the lifted fiber straight, W's closed jaw pushes its middle square to the span by 40 µm past
    where it met it, and EI = k L^3 / 192 (a clamped beam) comes out near the simulator's own E I."""
    dry_rig.new_sample(200)
    w_before = np.array(dry_rig.rig.manipulators["W"].position_um())
    result = dry_rig.cycle(200, test=ForceTest("bending"))
    assert result.outcome == "success", result.cause
    t = result.test
    assert "40 µm past where the jaw met it" in t["ended"] and t["failure_mode"] == "nothing broke within the limit"
    assert t["strength_role"] == "excluded"  # a stiffness, not a strength
    assert t["bending_EI_Nm2"] == pytest.approx(t["truth"]["bending_EI_Nm2"], rel=0.10)
    assert t["stiffness_N_per_m"] == pytest.approx(t["truth"]["stiffness_N_per_m"], rel=0.05)
    assert np.allclose(dry_rig.rig.manipulators["W"].position_um(), w_before, atol=0.5)  # W back where it was
