"""Each light driver against its simulator: the serial ASCII LED controller on
an in-process ``ledsim://`` line, the NI-DAQmx analog output on the simulated
DAQ; set, read back, a controller that does not answer, garbled and error
replies, a read-back that differs."""

from __future__ import annotations

import contextlib
import itertools
import sys
import tomllib
from dataclasses import replace
from importlib.resources import files

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import CommTimeout, DeviceError, LimitError, ProtocolError
from fibrobot_core.hardware.light_daq import INSTALL, NidaqLight, nidaqmx_status
from fibrobot_core.hardware.light_open import open_lights
from fibrobot_core.hardware.profile import profile_from_mapping
from fibrobot_core.sim import protocol_ledsim
from fibrobot_core.sim.daq import SimulatedDaq
from fibrobot_core.sim.led_controller import LedControllerSimulator

_names = itertools.count()


def builtin_lights() -> dict:
    """The built-in simulated profile's [lights] tables (a DC4100-type controller's commands)."""
    text = (files("fibrobot_core.hardware") / "rigs" / "fibrobot2_sim.toml").read_text()
    return tomllib.loads(text)["lights"]


def profile_with(lights: dict):
    return profile_from_mapping({"controllers": [{"name": "mcs0", "url": "sim", "sim_unit": 0}], "lights": lights},
                                "P.toml")


@contextlib.contextmanager
def led_lights(**change):
    """(clock, simulated controller, lights) for the built-in lights' specs with ``change`` applied,
    opened by the real driver on an in-process line."""
    clock = VirtualClock()
    sim = LedControllerSimulator(clock)
    name = f"test-leds-{next(_names)}"
    url = protocol_ledsim.register(name, sim)
    specs = {k: replace(s, **change) for k, s in profile_with(builtin_lights()).lights.items()}
    lights = None
    try:
        lights = open_lights(specs, urls={k: url for k in specs})
        yield clock, sim, lights
    finally:
        for light in (lights or {}).values():
            light.close()
        protocol_ledsim.unregister(name)


def test_a_set_level_reaches_the_controller_and_is_read_back():
    with led_lights() as (_clock, sim, lights):
        back = lights["backlight"]
        assert sim.mode == 1  # the profile's init put it in brightness mode
        assert sim.output_fraction(0) == 0.0  # opened at 0 %
        back.set_intensity_percent(40.0)
        assert sim.brightness[0] == 40.0 and sim.lit[0]
        assert sim.output_fraction(0) == pytest.approx(0.40)
        assert back.read_percent() == pytest.approx(40.0)
        assert back.intensity_percent == 40.0
        assert sim.output_fraction(1) == 0.0  # the calibration light's channel untouched
        back.set_intensity_percent(0.0)
        assert not sim.lit[0] and sim.output_fraction(0) == 0.0
        assert "read back 0 %" in back.describe()


def test_levels_are_sent_on_the_controllers_scale():
    with led_lights(level_max=100.0, level_step=1.0) as (_clock, sim, lights):
        lights["calibration"].set_intensity_percent(33.4)
        assert "bp 1 33" in sim.received
        assert sim.brightness[1] == 33.0


def test_a_controller_that_does_not_answer_is_one_timeout_line_after_its_timeout():
    with led_lights() as (clock, sim, lights):
        sim.faults.silent = True
        t0 = clock.now()
        with pytest.raises(CommTimeout) as info:
            lights["backlight"].set_intensity_percent(50.0)
        message = str(info.value)
        assert "\n" not in message
        assert message.startswith("backlight: the LED controller on ledsim://")
        assert "did not answer 'e?' within 0.1 s" in message and "line_ending" in message
        assert clock.now() - t0 == pytest.approx(0.1)  # the line's timeout, in simulated time


def test_a_wrong_line_ending_never_gets_an_answer():
    with pytest.raises(CommTimeout, match=r"did not answer 'e\?'.*line_ending \(\\r\)"):
        with led_lights(line_ending="\r"):
            pass


def test_a_garbled_reply_is_one_protocol_error_line():
    with led_lights() as (_clock, sim, lights):
        sim.faults.garble = True
        with pytest.raises(ProtocolError) as info:
            lights["backlight"].read_percent()
        assert "garbled" in str(info.value) and "\n" not in str(info.value)


def test_a_reply_the_pattern_cannot_read_is_refused_naming_the_pattern():
    with pytest.raises(ProtocolError, match=r"answered '0\.0' to 'bp\? 0', which the profile's reply pattern"):
        with led_lights(reply=r"LEVEL=(?P<level>[0-9.]+)"):  # the read-back of the opening's 0 %
            pass


def test_the_controllers_error_reply_is_one_device_error_line():
    # a profile whose scale is the controller's tenths of a percent: 100 % is sent as 1000, out of its range
    with led_lights(level_max=1000.0) as (_clock, sim, lights):
        with pytest.raises(DeviceError) as info:
            lights["backlight"].set_intensity_percent(100.0)
        message = str(info.value)
        assert "reports 'Error 2: Parameter out of range' after 'bp 0 1000'" in message and "\n" not in message
        assert sim.brightness[0] == 0.0


def test_a_read_back_that_differs_from_the_set_level_is_refused():
    with led_lights() as (_clock, sim, lights):
        sim.faults.drop_sets = True  # the set commands are lost on the line: the controller keeps its level
        with pytest.raises(DeviceError) as info:
            lights["backlight"].set_intensity_percent(70.0)
        assert "set to 70 % (level 70 of 100), the LED controller on" in str(info.value)
        assert "reads back 0" in str(info.value)
        assert lights["backlight"].intensity_percent == 0.0  # not taken: the rig does not claim it


def test_a_finer_step_than_the_controller_has_is_caught_by_the_read_back():
    # the controller keeps 0.1 % steps: 12.34 % asked in 0.01 % steps reads back 12.3
    with led_lights(level_step=0.01) as (_clock, _sim, lights):
        with pytest.raises(DeviceError, match="set to 12.34 % .*reads back 12.3"):
            lights["backlight"].set_intensity_percent(12.34)


def test_an_intensity_outside_0_to_100_percent_sends_nothing():
    with led_lights() as (_clock, sim, lights):
        before = len(sim.received)
        for bad in (-1.0, 100.5, float("nan"), True, "50"):
            with pytest.raises(LimitError):
                lights["backlight"].set_intensity_percent(bad)
        assert len(sim.received) == before


def test_an_acknowledgement_the_controller_does_not_send_is_a_timeout_at_opening():
    # the DC4100 answers nothing to a setting command: a profile expecting "OK" waits for it in vain
    with pytest.raises(CommTimeout, match="did not answer 'm 1' within 0.1 s"):
        with led_lights(ack="OK"):
            pass


# -- NI-DAQmx -------------------------------------------------------------------------------------------

def nidaq_spec(**change):
    lights = {"backlight": {"driver": "nidaqmx", "device": "sim", "channel": "ao0", "min_volts": 0.0,
                            "max_volts": 5.0, **change}}
    return profile_with(lights).lights["backlight"]


def test_the_daq_light_writes_volts_linear_in_percent():
    daq = SimulatedDaq()
    light = NidaqLight(nidaq_spec(min_volts=1.0, max_volts=4.0), daq)
    light.set_intensity_percent(50.0)
    assert daq.volts["sim/ao0"] == pytest.approx(2.5)
    assert daq.output_fraction("sim/ao0") == pytest.approx(0.5)
    light.set_intensity_percent(0.0)
    assert daq.volts["sim/ao0"] == pytest.approx(1.0)
    assert light.read_percent() is None and "no read-back" in light.describe()
    light.close()
    assert daq.writes == [("sim/ao0", 2.5), ("sim/ao0", 1.0)]


def test_a_daq_channel_that_does_not_exist_is_one_line_naming_it():
    with pytest.raises(DeviceError) as info:
        NidaqLight(nidaq_spec(channel="ao7"), SimulatedDaq())
    message = str(info.value)
    assert message.startswith("backlight: NI-DAQmx cannot open sim/ao7 (Physical channel specified does not exist")
    assert "\n" not in message and "NI MAX" in message


def test_a_daq_range_the_device_does_not_have_is_refused():
    # a device whose outputs give 0 .. 5 V only (NI's USB-6008 kind) cannot be asked for 10 V
    with pytest.raises(DeviceError, match="cannot open sim/ao0 .*not a supported value"):
        NidaqLight(nidaq_spec(min_volts=0.0, max_volts=10.0), SimulatedDaq(output_range_v=(0.0, 5.0)))
    # the profile's range is the device's at most: volts beyond it are refused before anything is sent
    with pytest.raises(Exception, match="max_volts = 12 V: out of range -10 .. 10 V"):
        nidaq_spec(max_volts=12.0)


def test_a_missing_nidaqmx_package_is_one_line_saying_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "nidaqmx", None)  # import nidaqmx raises ImportError
    assert nidaqmx_status() == INSTALL
    with pytest.raises(DeviceError) as info:
        NidaqLight(nidaq_spec(device="Dev1"))
    assert str(info.value) == f"backlight: {INSTALL}"
    assert "pip install 'fibrobot[daq]'" in str(info.value)


# -- the rig ------------------------------------------------------------------------------------------------

def test_rig_check_shows_each_light_with_its_read_back(capsys, tmp_path):
    from fibrobot_core.cli import main

    assert main(["rig-check", "--sim", "--data-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "  light backlight: serial-ascii on ledsim://" in out and "channel 0: 100 %, read back 100 %" in out
    assert "  light calibration light: serial-ascii on ledsim://" in out and "channel 1: 0 %, read back 0 %" in out


def test_a_rig_whose_led_controller_does_not_answer_does_not_open():
    from fibrobot_core.hardware.rig import Rig
    from fibrobot_core.sim import protocol_mcssim
    from fibrobot_core.sim.mcs_simulator import default_unit

    clock = VirtualClock()
    unit = default_unit(1, clock)
    leds = LedControllerSimulator(clock)
    leds.faults.silent = True
    name = f"test-rig-{next(_names)}"
    data = {"controllers": [{"name": "mcs1", "url": "COM3"}], "optics": {"enabled": False},
            "axes": {"gripper.N": {"controller": "mcs1", "channel": 0, "limits": [0, 1000]}},
            "lights": {"backlight": {**builtin_lights()["backlight"], "url": "COM4"}}}
    try:
        urls = {"mcs1": protocol_mcssim.register(name, unit)}
        light_urls = {"backlight": protocol_ledsim.register(name, leds)}
        with pytest.raises(CommTimeout) as info:
            Rig.open(profile_from_mapping(data, "P.toml"), clock=clock, urls=urls, light_urls=light_urls)
        assert str(info.value).startswith("backlight: the LED controller on ledsim://")
        assert leds.received == ["m 1", "e?"]  # the first error query unanswered: nothing else was tried
    finally:
        protocol_mcssim.unregister(name)
        protocol_ledsim.unregister(name)
