"""The ``[lights]`` tables of a rig profile: every malformed key refused in
one line naming it, the built-in profiles' lights simulated, and a real
profile's light on another device's port or mixed with simulated ones refused."""

from __future__ import annotations

import pytest

from fibrobot_core.errors import ProfileError
from fibrobot_core.hardware.profile import load_profile, profile_from_mapping
from fibrobot_core.hardware.profile_lights import NidaqLightSpec, SerialLightSpec

SERIAL = {"driver": "serial-ascii", "url": "COM4", "channel": 0, "set": "bp {channel} {level}",
          "get": "bp? {channel}"}


def problems(lights: dict, controllers=None) -> list[str]:
    data = {"controllers": controllers or [{"name": "mcs0", "url": "COM3"}], "lights": lights}
    with pytest.raises(ProfileError) as info:
        profile_from_mapping(data, "P.toml")
    return info.value.problems


def read(lights: dict):
    return profile_from_mapping({"controllers": [{"name": "mcs0", "url": "COM3"}], "lights": lights}, "P.toml")


def test_the_builtin_profiles_drive_both_lights_on_the_simulated_controller():
    for mode in ("dry-fiber", "wet"):
        from fibrobot_core.hardware.profile import builtin_profile
        profile = load_profile(builtin_profile(mode))
        assert set(profile.lights) == {"backlight", "calibration"}
        assert all(isinstance(s, SerialLightSpec) and s.simulated for s in profile.lights.values())
        assert profile.simulated


def test_a_light_left_out_has_no_driver_and_defaults_are_documented_values():
    profile = read({"backlight": dict(SERIAL)})
    spec = profile.lights["backlight"]
    assert "calibration" not in profile.lights
    assert (spec.line_ending, spec.baudrate, spec.timeout_s, spec.level_max, spec.level_step) == (
        "\r\n", 115200, 0.5, 100.0, 1.0)
    assert read({"backlight": {"driver": "none"}}).lights == {}


@pytest.mark.parametrize(("light", "expected"), [
    ({**SERIAL, "sett": "x"}, "P.toml: lights.backlight: unknown key 'sett' (did you mean 'set'?)"),
    ({**SERIAL, "set": "bp {channel}"}, "lights.backlight.set = 'bp {channel}': has no {level}"),
    ({**SERIAL, "set": "bp {chanel} {level}"}, "lights.backlight.set = 'bp {chanel} {level}': unknown field "
                                                "{chanel}"),
    ({**SERIAL, "get": "bp? {channel} {level}"}, "lights.backlight.get = 'bp? {channel} {level}': unknown field "
                                                  "{level}"),
    ({**SERIAL, "set": "bp {channel} {level:q}"}, "cannot be filled in"),
    ({**SERIAL, "set": "bp {channel {level}"}, "not a command template"),
    ({**SERIAL, "set": "bp {channel} {level} µ"}, "not ASCII"),
    ({**SERIAL, "reply": "([0-9]+)"}, "lights.backlight.reply = '([0-9]+)': has no group (?P<level>...)"),
    ({**SERIAL, "reply": "(?P<level>[0-9+)"}, "lights.backlight.reply = '(?P<level>[0-9+)': not a regular "
                                              "expression"),
    ({**SERIAL, "line_ending": "\r\r"}, "lights.backlight.line_ending = '\\r\\r': allowed"),
    ({**SERIAL, "level_max": 0}, "lights.backlight.level_max = 0: out of range: above 0"),
    ({**SERIAL, "level_step": 500}, "lights.backlight.level_step = 500: above level_max (100)"),
    ({**SERIAL, "baudrate": 12345}, "lights.backlight.baudrate = 12345 baud: must be one of"),
    ({**SERIAL, "timeout_s": 0}, "lights.backlight.timeout_s = 0 s: out of range 0.01 .. 60 s"),
    ({**SERIAL, "channel": 2.5}, "lights.backlight.channel = 2.5: expected the channel as the controller names it"),
    ({k: v for k, v in SERIAL.items() if k != "channel"}, "P.toml: lights.backlight: missing 'channel'"),
    ({k: v for k, v in SERIAL.items() if k != "set"}, "P.toml: lights.backlight: missing 'set'"),
    ({**SERIAL, "init": "m 1"}, "lights.backlight.init = 'm 1': expected a list of command strings"),
    ({**SERIAL, "error_query": "e?"}, "error_query and no_error go together"),
    ({**SERIAL, "driver": "serial"}, "lights.backlight: driver = 'serial': give one of 'serial-ascii', 'nidaqmx', "
                                     "'none'"),
    ({"driver": "nidaqmx", "device": "Dev1", "channel": "ao0", "min_volts": 5, "max_volts": 0},
     "min_volts (5 V, the light off) must be below max_volts (0 V, full light)"),
    ({"driver": "nidaqmx", "device": "Dev1", "channel": "ao0", "url": "COM4"},
     "lights.backlight: unknown key 'url'"),
    ({"driver": "nidaqmx", "channel": "ao0"}, "P.toml: lights.backlight: missing 'device'"),
])
def test_a_malformed_light_is_one_line_naming_the_key(light, expected):
    lines = problems({"backlight": light})
    assert len(lines) == 1, lines
    assert expected in lines[0]


def test_an_unknown_light_is_refused_with_the_nearest_name():
    lines = problems({"backlite": dict(SERIAL)})
    assert lines == ["P.toml: lights: unknown light 'backlite' (did you mean 'backlight'?); known: backlight, "
                     "calibration"]


def test_a_light_on_a_controllers_port_is_refused():
    lines = problems({"backlight": {**SERIAL, "url": "com3"}})
    assert lines == ["P.toml: lights.backlight.url = 'com3': controllers[0] (mcs0) is on that port already (one "
                     "port, one device)"]


def test_two_lights_on_one_controller_share_its_line_settings_and_not_a_channel():
    ok = read({"backlight": dict(SERIAL), "calibration": {**SERIAL, "channel": 1}})
    assert {s.channel for s in ok.lights.values()} == {0, 1}
    lines = problems({"backlight": dict(SERIAL), "calibration": {**SERIAL, "baudrate": 9600}})
    assert any("baudrate 9600 differs from lights.backlight's 115200 on the same port" in x for x in lines)
    lines = problems({"backlight": dict(SERIAL), "calibration": dict(SERIAL)})
    assert any("lights.calibration.channel = 0: lights.backlight is on that channel" in x for x in lines)


def test_a_simulated_light_makes_a_real_profile_mixed():
    real = {"controllers": [{"name": "mcs0", "url": "COM3"}], "optics": {"enabled": False},
            "cameras": [{"name": "a", "source": "replay", "path": "x"}, {"name": "b", "source": "replay", "path": "y"}]}
    assert not profile_from_mapping({**real, "lights": {"backlight": dict(SERIAL)}}, "P.toml").partly_simulated
    profile = profile_from_mapping({**real, "lights": {"backlight": {**SERIAL, "url": "sim"}}}, "P.toml")
    assert profile.partly_simulated and not profile.simulated
    daq = read({"calibration": {"driver": "nidaqmx", "device": "Dev1", "channel": "ao1"}}).lights["calibration"]
    assert isinstance(daq, NidaqLightSpec) and daq.physical_channel == "Dev1/ao1" and not daq.simulated
