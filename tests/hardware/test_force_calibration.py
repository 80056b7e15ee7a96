"""Force sensor calibrations: raw -> calibrated force and the sensor's own compliance, the store's
history (never overwritten, oldest first, the newest used), and the newest applied when the rig opens."""

from __future__ import annotations

import datetime as dt
import json

import pytest

from fibrobot_core.calibration.force import (
    NOMINAL,
    ForceCalibration,
    ForceCalibrationStore,
    load_force_calibration,
    new_calibration,
)
from fibrobot_core.errors import BadInputError, ParameterError
from fibrobot_core.hardware.profile import builtin_profile, load_profile
from fibrobot_core.sim.devices import SimulatedDevices

T0 = dt.datetime(2025, 3, 1, 9, 30, tzinfo=dt.UTC)


def test_raw_to_calibrated_and_the_sensors_own_deflection():
    cal = ForceCalibration(sensor="S force", scale=1.05, offset_uN=2.0, stiffness_N_per_m=50.0)
    assert cal.apply(102.0) == pytest.approx(105.0)
    assert cal.raw_of(105.0) == pytest.approx(102.0)
    assert cal.deflection_um(1000.0) == pytest.approx(20.0)  # 1 mN on 50 N/m: 20 µm
    assert cal.displacement_without_sensor_um(120.0, 1000.0) == pytest.approx(100.0)
    assert NOMINAL.apply(12.5) == 12.5 and NOMINAL.deflection_um(1e6) == 0.0 and not NOMINAL.calibrated


@pytest.mark.parametrize("fields, match", [
    ({"scale": 0.0}, r"scale = 0.0: give a finite number above 0"),
    ({"scale": float("inf")}, r"scale = inf"),
    ({"offset_uN": float("nan")}, r"offset_uN = nan: give a finite number \(µN\)"),
    ({"stiffness_N_per_m": -1.0}, r"stiffness_N_per_m = -1.0: give a finite number above 0 \(N/m\), or leave it out"),
    ({"created": "yesterday"}, r"created = 'yesterday' is not an ISO 8601 date"),
])
def test_a_calibration_out_of_range_is_refused(fields, match):
    with pytest.raises(ParameterError, match=match):
        ForceCalibration(sensor="W force", **fields)


def test_the_store_keeps_the_history(tmp_path):
    store = ForceCalibrationStore(tmp_path / "force")
    assert store.history() == [] and store.latest("W force") is None  # (no folder yet: empty)
    first = new_calibration("W force", attached_to="W", scale=1.02, offset_uN=0.3, stiffness_N_per_m=80.0,
                            by="A. Operator", reference="0.500 g weight (4903 µN)", created=T0)
    second = new_calibration("W force", attached_to="W", scale=1.03, by="A. Operator",
                             reference="calibrated spring k = 1.00 N/m", created=T0 + dt.timedelta(days=7))
    other = new_calibration("S force", attached_to="S", scale=0.98, created=T0 + dt.timedelta(days=1))
    p2 = store.save(second)
    p1 = store.save(first)
    store.save(other)
    again = store.save(second)  # the same time: another file, never overwritten
    assert p2.name == "20250308T093000Z_w-force.json" and again.name == "20250308T093000Z_w-force_2.json"
    assert [c.calibration for c in store.history("W force")] == [first, second, second]
    assert store.latest("W force").calibration == second and store.latest("S force").calibration == other
    assert load_force_calibration(p1) == first
    doc = json.loads(p1.read_text(encoding="utf-8"))
    assert doc["format"] == "fibrobot.force-calibration" and doc["version"] == 1
    assert doc["created"] == "2025-03-01T09:30:00+00:00" and doc["stiffness_N_per_m"] == 80.0
    assert doc["by"] == "A. Operator" and doc["reference"] == "0.500 g weight (4903 µN)"
    with pytest.raises(BadInputError, match="it has no date"):
        store.save(ForceCalibration(sensor="W force"))


def test_a_damaged_file_is_refused_not_passed_over(tmp_path):
    store = ForceCalibrationStore(tmp_path)
    store.save(new_calibration("W force", scale=1.1, created=T0))
    (tmp_path / "20250401T000000Z_w-force.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(BadInputError, match=r"force calibration .*20250401T000000Z_w-force.json is corrupt .*move "
                                            r"it out of the folder"):
        store.latest("W force")
    (tmp_path / "20250401T000000Z_w-force.json").write_text(json.dumps(
        {"format": "fibrobot.force-calibration", "version": 1, "sensor": "W force", "created": T0.isoformat(),
         "scale": -2}), encoding="utf-8")
    with pytest.raises(BadInputError, match=r"is damaged: force calibration of W force: scale = -2"):
        store.latest("W force")
    (tmp_path / "20250401T000000Z_w-force.json").write_text(json.dumps({"format": "other"}), encoding="utf-8")
    with pytest.raises(BadInputError, match="is not a Fibrobot force calibration"):
        store.latest("W force")


def test_the_newest_calibration_is_applied_when_the_rig_opens(tmp_path):
    store = ForceCalibrationStore(tmp_path)
    store.save(new_calibration("W force", attached_to="W", scale=1.5, created=T0))
    newest = store.save(new_calibration("W force", attached_to="W", scale=2.0, offset_uN=40.0, created=T0 +
                                        dt.timedelta(hours=1)))
    devices = SimulatedDevices.open(load_profile(builtin_profile("dry-fiber")), reference=False,
                                    force_calibrations=tmp_path)
    try:
        w, s = devices.rig.force_sensor_on("W"), devices.rig.force_sensor_on("S")
        assert w.calibration == load_force_calibration(newest) and s.calibration is NOMINAL
        devices.force_device("W force").noise_uN = 0.0
        devices.set_force_load("W force", 100.0)  # + the simulated offset, 40 µN (not tared)
        assert w.read().force_uN == pytest.approx(200.0, abs=0.5)
        assert "calibrated 2025-03-01T10:30:00+00:00 (scale 2, offset 40 µN)" in w.describe()
    finally:
        devices.close()


def test_a_calibration_made_on_another_gripper_is_refused_at_opening(tmp_path):
    ForceCalibrationStore(tmp_path).save(new_calibration("W force", attached_to="N", scale=1.5, created=T0))
    with pytest.raises(BadInputError, match=r"was made with W force on N; the profile puts it on W: calibrate it "
                                            r"again where it is"):
        SimulatedDevices.open(load_profile(builtin_profile("dry-fiber")), reference=False, force_calibrations=tmp_path)


def test_rig_check_reads_each_force_sensor_with_its_calibration(capsys, tmp_path):
    from fibrobot_core.cli import main
    from fibrobot_core.station.data_dir import DataDir

    folder = DataDir(tmp_path).force_calibrations(load_profile(builtin_profile("dry-fiber")).name)
    ForceCalibrationStore(folder).save(new_calibration("S force", attached_to="S", scale=1.25, created=T0))
    assert main(["rig-check", "--sim", "--data-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "  force sensor W force on W: mcs, range ±20000 µN, not calibrated (the sensor's own reading) (MCS mcs1 " \
           "channel 6, GF): reads +" in out
    assert "  force sensor S force on S: mcs, range ±200000 µN, calibrated 2025-03-01T09:30:00+00:00 (scale 1.25, " \
           "offset 0 µN)" in out
