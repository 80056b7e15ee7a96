"""The sensor check before a session: the reference push's slope fitted on hand-made curves with known answers,
the reference's two axes read as one force, and on the simulated rig each gripper's load-path compliance found
within 1 % of the simulator's own springs, kept with its history, and subtracted by the tests that follow."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fibrobot_core.automation.force_tests import ForceTest
from fibrobot_core.automation.rig_compliance import ReferenceForce, fit_contact_slope
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.calibration.rig_compliance import RigComplianceStore
from fibrobot_core.errors import BadInputError
from fibrobot_core.hardware.force_sensors import ForceSample
from fibrobot_core.station.sensor_check import compliance_store, simulated_compliance_truth


def _push(k_N_per_m: float, contact_um: float, noise_uN: float, seed: int = 0, end_um: float = 40.0):
    rng = np.random.default_rng(seed)
    d = np.arange(0.0, end_um, 0.02)
    f = k_N_per_m * np.clip(d - contact_um, 0.0, None) + rng.normal(0.0, noise_uN, d.size)
    return d, f


def test_the_contact_slope_is_fitted_past_the_toe_of_a_noisy_push():
    d, f = _push(1324.5, contact_um=30.0, noise_uN=2.0)
    slope, rms, n = fit_contact_slope(d, f)
    assert slope == pytest.approx(1324.5, rel=0.002)
    assert rms == pytest.approx(2.0, rel=0.3) and n > 100


def test_a_push_that_met_nothing_or_did_not_rise_is_refused_with_what_to_do():
    d = np.linspace(0.0, 40.0, 200)
    with pytest.raises(BadInputError, match="reference felt nothing"):
        fit_contact_slope(d, np.zeros_like(d))
    with pytest.raises(BadInputError, match="samples on its slope"):
        fit_contact_slope(d[:3], np.array([0.0, 10.0, 20.0]))


class _Fake:
    def __init__(self, name, value, t0):
        self.name, self.value, self.t0, self.range_uN, self.max_rate_hz, self.tared = name, value, t0, 1e6, 500.0, 0

    def read(self):
        return ForceSample(self.value, self.t0, self.t0 + 0.001)

    def tare(self):
        self.tared += 1


def test_a_two_axis_reference_reads_the_force_in_the_glass_plane_whatever_its_direction():
    x, y = _Fake("ref x", 3000.0, 1.0), _Fake("ref y", -4000.0, 2.0)
    ref = ReferenceForce([x, y])
    s = ref.read()
    assert s.force_uN == pytest.approx(5000.0)
    assert (s.t_sent_s, s.t_received_s) == (1.0, 2.001)  # from the first query's sending to the last reply
    assert ref.max_rate_hz == 500.0
    ref.tare()
    assert x.tared == y.tared == 1


def test_the_sensor_check_finds_each_grippers_compliance_and_the_next_test_subtracts_it(bond_rig, tmp_path):
    run = RunFolder(tmp_path, "bond")
    bond_rig.use_run(run)
    check = bond_rig.check_sensors()
    truth = simulated_compliance_truth(bond_rig)
    assert {g.gripper for g in check.grippers} == {"N", "S", "W"} and not check.failed
    for g in check.grippers:  # the simulator's own springs: each gripper's arm, and its sensor's
        assert g.compliance_um_per_uN == pytest.approx(truth[g.gripper], rel=0.01), g
    sensors = {g.gripper: g for g in check.grippers}
    assert sensors["W"].sensor == "W force" and sensors["W"].sensor_ok  # the sensor check: W reads the reference
    assert sensors["N"].sensor is None  # N has no sensor of its own: only its compliance
    assert {t.sensor for t in check.tares} >= {"W force", "S force", "reference x", "reference y"}
    # kept with its history, and in the run folder
    (stored,) = compliance_store(bond_rig).history()
    assert stored[1] == check
    (written,) = (run.folder / "sensor_checks").glob("*.json")
    assert json.loads(written.read_text())["grippers"][0]["gripper"] in ("N", "S", "W")
    (recorded,) = run.record.sensor_checks(run.run_id)  # and in the record, with its run
    assert recorded["created"] == check.created
    # the stage back where it was: the sample's grasp targets still where they were seen
    assert bond_rig.rig.xy_stage.position_um() == pytest.approx((0.0, 0.0), abs=0.01)
    bond_rig.new_sample(101)
    result = bond_rig.cycle(101, test=ForceTest("bond-shear"))
    assert result.outcome == "success", result.cause
    t = result.test
    assert t["rig_compliance"]["grippers"] == ["W"] and t["rig_compliance"]["check"] == check.created
    assert t["stiffness_N_per_m"] == pytest.approx(t["truth"]["stiffness_N_per_m"], rel=0.1)
    (row,) = run.record.tests()
    assert row["sensor_check"] == check.created  # the check the curve was corrected with
    run.close()


def test_a_damaged_check_in_the_store_is_named_not_passed_over(tmp_path):
    store = RigComplianceStore(tmp_path)
    (tmp_path / "20260101T000000Z_compliance.json").write_text("{not json")
    with pytest.raises(BadInputError, match="20260101T000000Z_compliance.json"):
        store.latest()
