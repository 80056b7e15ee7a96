"""The force sensors' drivers against their simulators: McsForceSensor reading GF through the real
MCS driver over an in-process line to the simulated controller (read, tare, noise, drift,
saturation, a controller that does not answer or refuses), DaqForceSensor on the simulated
NI DAQ's analog input (and without the nidaqmx package), and the force sensors of the simulated rig."""

from __future__ import annotations

import statistics

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import CommTimeout, ControllerError, DeviceError, ParameterError
from fibrobot_core.hardware import force_daq
from fibrobot_core.hardware.force_daq import INSTALL, TARE_READS, DaqForceSensor
from fibrobot_core.hardware.force_mcs import GF_UNITS_PER_UN, McsForceSensor
from fibrobot_core.hardware.force_sensors import ForceOverload, ForceSample
from fibrobot_core.hardware.profile import builtin_profile, load_profile
from fibrobot_core.hardware.profile_force import DaqForceSpec, McsForceSpec
from fibrobot_core.sim.daq import SimForceTransducer, SimulatedDaq
from fibrobot_core.sim.devices import SimulatedDevices
from fibrobot_core.sim.mcs_simulator import Faults
from tests.hardware.conftest import simulated_unit

W = McsForceSpec(name="W force", attached_to="W", controller="mcs1", channel=6, range_uN=20_000.0, max_rate_hz=100.0)


def _sensor(sim, ctl, clock, *, noise=0.0, drift=0.0, offset=0.0, spec=W):
    device = sim.channels[6].force
    device.noise_uN, device.drift_uN_per_s, device.offset_uN, device.range_uN = noise, drift, offset, spec.range_uN
    device.t0_s = clock.now()
    return McsForceSensor(spec, ctl, clock), device


def test_gf_is_read_over_the_wire_in_tenths_of_a_micronewton():
    with simulated_unit(1) as (clock, sim, ctl):
        sensor, device = _sensor(sim, ctl, clock)
        device.load_uN = lambda: 1234.56
        clock.sleep(1.0)
        now = clock.now()
        sample = sensor.read()
        assert isinstance(sample, ForceSample)
        assert sample.force_uN == pytest.approx(1234.6)  # quantised to 1/10 µN by the controller
        assert sample.t_sent_s <= sample.t_s <= sample.t_received_s and sample.t_sent_s == pytest.approx(now)
        command, reply = sim.log[-1]
        assert command == b":GF6\n" and reply == b":F6,12346\n"
        assert ctl.force(6) == 12346 and GF_UNITS_PER_UN == 10


def test_tare_zeroes_the_offset_with_szf():
    with simulated_unit(1) as (clock, sim, ctl):
        sensor, device = _sensor(sim, ctl, clock, offset=40.0, noise=0.2)
        assert sensor.read().force_uN == pytest.approx(40.0, abs=1.5)
        sensor.tare()
        assert sim.log[-1] == (b":SZF6\n", b":E6,0\n")
        assert abs(sensor.read().force_uN) < 1.5
        device.load_uN = lambda: -500.0
        assert sensor.read().force_uN == pytest.approx(-500.0, abs=1.5)
        sim.power_cycle()  # the tare is the controller's: lost with its power
        device.load_uN = lambda: 0.0
        assert sensor.read().force_uN == pytest.approx(40.0, abs=1.5)


def test_noise_sigma_is_the_simulated_sensors():
    with simulated_unit(1) as (clock, sim, ctl):
        sensor, _device = _sensor(sim, ctl, clock, noise=0.5)
        values = [sensor.read().force_uN for _ in range(2000)]
        assert abs(statistics.fmean(values)) < 0.05
        assert 0.45 < statistics.stdev(values) < 0.55  # (the 1/10 µN steps add 0.03 µN σ)


def test_drift_grows_linearly_on_the_simulated_clock():
    with simulated_unit(1) as (clock, sim, ctl):
        sensor, _device = _sensor(sim, ctl, clock, drift=0.02)
        first = sensor.read()
        clock.sleep(100.0)
        later = sensor.read()
        assert later.force_uN - first.force_uN == pytest.approx(2.0, abs=0.11)
        assert later.t_s - first.t_s == pytest.approx(100.0)


@pytest.mark.parametrize("load", [25_000.0, -20_000.0])
def test_a_saturated_reading_is_an_overload(load):
    with simulated_unit(1) as (clock, sim, ctl):
        sensor, device = _sensor(sim, ctl, clock)
        device.load_uN = lambda: load
        with pytest.raises(ForceOverload, match=r"W force: the sensor reads [+-]20000\.0 µN, at or beyond its range "
                                                r"±20000 µN: the reading is saturated; take the load off W"):
            sensor.read()
        assert ctl.force(6) == (1 if load > 0 else -1) * 200_000  # the controller clips at the range
        device.load_uN = lambda: 19_999.0
        assert sensor.read().force_uN == pytest.approx(19_999.0)


def test_a_controller_that_does_not_answer_is_a_timeout_naming_the_sensor():
    with simulated_unit(1, timeout_s=0.01) as (clock, sim, ctl):
        sensor, _device = _sensor(sim, ctl, clock)
        sim.set_faults(Faults(drop_reply=1.0))
        with pytest.raises(CommTimeout, match=r"W force \(controller mcs1, channel 6\) could not be read: .*no reply "
                                              r"to ':GF6' within 0.01 s"):
            sensor.read()
        assert sum(1 for command, _reply in sim.log if command == b":GF6\n") == 5  # asked again 4 times
        with pytest.raises(CommTimeout, match="could not be tared"):
            sensor.tare()


def test_a_lost_reply_is_asked_again():
    with simulated_unit(1) as (clock, sim, ctl):
        sensor, device = _sensor(sim, ctl, clock)
        device.load_uN = lambda: 12.3
        sim.set_faults(Faults(drop_reply=0.3, garble=0.1, seed=3))
        assert [sensor.read().force_uN for _ in range(20)] == [pytest.approx(12.3)] * 20
        assert ctl.counts["retried"] > 0


def test_an_error_reply_is_a_controller_error_naming_the_sensor():
    with simulated_unit(1) as (clock, sim, ctl):
        wrong = McsForceSpec(name="W force", attached_to="W", controller="mcs1", channel=2, range_uN=20_000.0,
                             max_rate_hz=100.0)  # a gripper's positioner: no force sensor there
        sensor = McsForceSensor(wrong, ctl, clock)
        with pytest.raises(ControllerError, match=r"W force \(controller mcs1, channel 2\) could not be read: "
                                                  r"controller error 145 \(wrong end effector type\) on channel 2 "
                                                  r"for 'GF': is the sensor plugged into") as info:
            sensor.read()
        assert info.value.code == 145
        with pytest.raises(ControllerError, match="could not be tared"):
            sensor.tare()


def test_the_force_channel_refuses_other_commands():
    with simulated_unit(1) as (_clock, sim, _ctl):
        def ask(line):
            return sim.handle(f":{line}\n".encode()).decode().strip()

        assert ask("GCT6") == ":CT6,1" and ask("GST6") == ":E6,129" and ask("GS6") == ":S6,0"
        assert ask("MPA6,1000,0") == ":E6,129" and ask("MGOA6,100,100") == ":E6,145" and ask("S6") == ":E6,0"
        assert ask("GF6,1") == ":E6,6" and ask("GF9") == ":E9,154"


# -- the DAQ -------------------------------------------------------------------------------------------
PROBE = DaqForceSpec(name="probe force", attached_to="probe", device="sim", channel="ai0",
                     sensitivity_uN_per_V=1000.0, range_uN=5000.0, max_rate_hz=1000.0, offset_V=0.1)


def _daq_sensor(*, noise_V=0.0, extra_offset_V=0.02, spec=PROBE):
    clock = VirtualClock()
    daq = SimulatedDaq(clock=clock)
    transducer = daq.attach("sim/ai0", SimForceTransducer(sensitivity_uN_per_V=1000.0, offset_V=0.1 + extra_offset_V,
                                                          noise_V=noise_V))
    return DaqForceSensor(spec, clock, daq), transducer, daq


def test_the_daq_sensor_converts_volts_and_tares_by_the_mean_of_reads():
    sensor, transducer, daq = _daq_sensor(noise_V=0.001)
    transducer.load_uN = lambda: 500.0
    assert sensor.read().force_uN == pytest.approx(520.0, abs=5)  # the profile's offset is 0.02 V off
    transducer.load_uN = lambda: 0.0
    reads = daq.reads
    sensor.tare()
    assert daq.reads - reads == TARE_READS and sensor.offset_V == pytest.approx(0.12, abs=0.0005)
    transducer.load_uN = lambda: 500.0
    values = [sensor.read().force_uN for _ in range(500)]
    assert statistics.fmean(values) == pytest.approx(500.0, abs=0.5)
    assert 0.9 < statistics.stdev(values) < 1.1  # 1 mV of noise at 1000 µN/V
    assert "NI-DAQmx sim/ai0, 1000 µN/V" in sensor.describe()
    sensor.close()


@pytest.mark.parametrize("load, spec", [(6000.0, PROBE), (-20_000.0, PROBE),
                                        (20_000.0, DaqForceSpec(**{**vars(PROBE), "range_uN": 50_000.0}))])
def test_the_daq_sensor_saturates_at_its_range_or_the_inputs(load, spec):
    sensor, transducer, _daq = _daq_sensor(spec=spec)
    transducer.load_uN = lambda: load
    with pytest.raises(ForceOverload, match=r"probe force: the sensor reads [+-]\d+\.\d µN, at or beyond its range"):
        sensor.read()


def test_the_daq_sensor_without_nidaqmx_says_what_to_install(monkeypatch):
    monkeypatch.setattr(force_daq, "_import_nidaqmx", lambda: None)
    with pytest.raises(DeviceError, match=r"probe force: NI-DAQmx force sensors need the optional 'nidaqmx' "
                                          r"package: pip install 'fibrobot\[daq\]'"):
        DaqForceSensor(PROBE, VirtualClock())
    assert "fibrobot[daq]" in INSTALL


def test_the_daq_sensor_on_an_input_the_device_lacks_is_refused():
    spec = DaqForceSpec(**{**vars(PROBE), "channel": "ai9"})
    with pytest.raises(DeviceError, match=r"probe force: NI-DAQmx cannot open sim/ai9 \(Physical channel specified "
                                          r"does not exist"):
        DaqForceSensor(spec, VirtualClock(), SimulatedDaq())


def test_a_daq_read_error_names_the_sensor():
    sensor, _transducer, _daq = _daq_sensor()
    sensor._task.close()
    with pytest.raises(DeviceError, match=r"probe force: NI-DAQmx could not read sim/ai0 \(The task has been closed"):
        sensor.read()


# -- the simulated rig ---------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["dry-fiber", "wet"])
def test_the_simulated_rigs_have_force_sensors_on_w_and_s(mode):
    devices = SimulatedDevices.open(load_profile(builtin_profile(mode)), reference=False)
    try:
        rig = devices.rig
        assert list(rig.force_sensors)[:2] == ["W force", "S force"]
        assert list(rig.force_sensors)[2:] == (["reference x", "reference y"] if mode == "dry-fiber" else [])
        w, s = rig.force_sensor_on("W"), rig.force_sensor_on("S")
        assert (w.name, w.range_uN, s.name, s.range_uN) == ("W force", 20_000.0, "S force", 200_000.0)
        assert w.clock is rig.clock and w.max_rate_hz == 100.0
        with pytest.raises(ParameterError, match=r"no force sensor on 'N' .*on: W \(W force\), S \(S force\)"):
            rig.force_sensor_on("N")
        assert w.read().force_uN == pytest.approx(40.0, abs=3)  # the simulated offset until tared
        w.tare()
        devices.set_force_load("W force", 1500.0)
        assert w.read().force_uN == pytest.approx(1500.0, abs=3)
        devices.set_force_load("S force", lambda: 250_000.0)
        with pytest.raises(ForceOverload):
            s.read()
    finally:
        devices.close()


def test_a_simulated_daq_force_sensor_in_a_profile():
    import tomllib
    data = tomllib.loads(builtin_profile("dry-fiber").read_text(encoding="utf-8"))
    data["force_sensors"][0] = {"name": "W force", "kind": "daq", "attached_to": "W", "device": "sim",
                                "channel": "ai2", "sensitivity_uN_per_V": 2000.0, "offset_V": 0.05,
                                "range_uN": 15_000.0, "max_rate_hz": 1000.0,
                                "simulated": {"noise_uN": 0.0, "drift_uN_per_s": 0.0, "offset_uN": 10.0}}
    from fibrobot_core.hardware.profile import profile_from_mapping
    profile = profile_from_mapping(data, "P.toml")
    assert profile.simulated
    devices = SimulatedDevices.open(profile, reference=False)
    try:
        w = devices.rig.force_sensor_on("W")
        assert isinstance(w, DaqForceSensor) and w.read().force_uN == pytest.approx(10.0)
        devices.set_force_load("W force", 700.0)
        assert w.read().force_uN == pytest.approx(710.0)
        assert devices.daq.input_volts("sim/ai2") == pytest.approx(0.05 + 710.0 / 2000.0)
    finally:
        devices.close()
