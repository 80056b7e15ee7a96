"""Rig profiles validated completely: every problem of a profile in one pass,
one line each, naming the field and what to do -- never a traceback, never a
mistake that switches safety off silently (issue 19)."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import pytest

from fibrobot_core.errors import BadInputError, ProfileError
from fibrobot_core.hardware.profile import builtin_profile, load_profile, profile_from_mapping

RIGS = Path(builtin_profile("dry-fiber")).parent
SOURCE = "P.toml"


def fibrobot2() -> dict:
    """The built-in Fibrobot II profile as a mapping (a valid profile to spoil)."""
    return tomllib.loads((RIGS / "fibrobot2_sim.toml").read_text(encoding="utf-8"))


def problems_of(data: dict) -> list[str]:
    with pytest.raises(ProfileError) as info:
        profile_from_mapping(data, SOURCE)
    lines = str(info.value).splitlines()
    assert lines == info.value.problems
    assert all(line.startswith(f"{SOURCE}: ") for line in lines), lines
    return lines


def _set(path: tuple, value):
    def spoil(d):
        target = d
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return spoil


def _two(*spoilers):
    def spoil(d):
        for s in spoilers:
            s(d)
    return spoil


def _second_controller_on_the_first_port(url):
    def spoil(d):
        d["controllers"][0]["url"] = url
        d["controllers"][1]["url"] = url
        for c in d["controllers"]:
            c.pop("sim_unit", None)
    return spoil


def _drop(path: tuple):
    def spoil(d):
        target = d
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]
    return spoil


#: (case id, how the valid profile is spoilt, words the one line must hold)
BAD_PROFILES = [
    # the cases
    ("speed typo", _set(("axes", "N.x", "speeed"), 5),
     ['axes."N.x"', "unknown key 'speeed'", "did you mean 'speed'"]),
    ("keep-out low above high", _set(("keep_out", 0, "high"), [10000, 10000, -11000]),
     ["keep_out[0]", "z", "low -10000", "high -11000"]),
    ("keep-out NaN bound", _set(("keep_out", 1, "low"), [-10000, math.nan, -10000]),
     ["keep_out[1].low[1] = nan", "finite"]),
    ("keep-out infinite bound", _set(("keep_out", 2, "high"), [10000, 10000, math.inf]),
     ["keep_out[2].high[2] = inf", "finite"]),
    ("keep-out manipulator n", _set(("keep_out", 0, "manipulator"), "n"),
     ["keep_out[0].manipulator = 'n'", "did you mean 'N'"]),
    ("speed sent as 0", _set(("axes", "N.x", "speed"), 0.0001),
     ['axes."N.x".speed = 0.0001 µm/s', "0.001 .. 100000 µm/s"]),
    ("infinite speed", _set(("axes", "N.y", "speed"), math.inf),
     ['axes."N.y".speed = inf µm/s', "finite"]),
    ("NaN speed", _set(("axes", "rotary", "speed"), math.nan),
     ['axes.rotary.speed = nan deg/s', "finite"]),
    ("zero speed", _set(("axes", "gripper.N", "speed"), 0),
     ['axes."gripper.N".speed = 0 µm/s', "speed control off"]),
    ("string baud rate", _set(("controllers", 0, "baudrate"), "115200"),
     ["controllers[0].baudrate = '115200'", "a whole number", "a string"]),
    ("baud rate the MCS lacks", _set(("controllers", 1, "baudrate"), 100000),
     ["controllers[1].baudrate = 100000", "9600, 19200, 38400, 57600, 115200"]),
    ("list for a table", _set(("gripper",), [250, 250]), ["gripper", "a table", "a list"]),
    ("list for an axis table", _set(("axes", "N.z"), [0, 1]), ['axes."N.z"', "a table", "a list"]),
    ("table for a list", _set(("controllers",), {"name": "mcs0", "url": "sim"}),
     ["controllers", "[[controllers]]", "a table"]),
    ("two controllers on one port", _second_controller_on_the_first_port("/dev/ttyUSB0"),
     ["controllers[1].url = '/dev/ttyUSB0'", "controllers[0] (mcs0)", "one port"]),
    ("two controllers on one simulated unit", _set(("controllers", 1, "sim_unit"), 0),
     ["controllers[1].sim_unit = 0", "mcs0"]),
    ("one channel twice", _set(("axes", "N.y", "channel"), 0),
     ['axes."N.y".channel = 0', 'axes."N.x"', "mcs0"]),
    ("limits of 1e12", _set(("axes", "stage.x", "limits"), [-1e12, 20000]),
     ['axes."stage.x".limits[0] = -1e+12 µm', "-2147483 .. 2147483 µm"]),
    ("limits in the wrong order", _set(("axes", "stage.y", "limits"), [500, -500]),
     ['axes."stage.y".limits = [500, -500]', "low", "below"]),
    ("NaN limit", _set(("axes", "S.x", "limits"), [math.nan, 10]), ['axes."S.x".limits[0] = nan µm', "finite"]),
    # more of the same kinds, at every level
    ("unknown top-level key", _set(("colour",), "red"), ["unknown key 'colour'", "name"]),
    ("top-level typo", _set(("keepout",), []), ["unknown key 'keepout'", "did you mean 'keep_out'"]),
    ("controller typo", _set(("controllers", 0, "baud"), 9600),
     ["controllers[0]", "unknown key 'baud'", "did you mean 'baudrate'"]),
    ("keep-out typo", _set(("keep_out", 0, "hihg"), [0, 0, 0]),
     ["keep_out[0]", "unknown key 'hihg'", "did you mean 'high'"]),
    ("camera typo", _set(("cameras", 0, "serail"), "123"),
     ["cameras[0]", "unknown key 'serail'", "did you mean 'serial'"]),
    ("optics typo", _set(("optics", "zoom_moter"), 2), ["optics", "unknown key 'zoom_moter'", "'zoom_motor'"]),
    ("gripper typo", _set(("gripper", "tip_width"), 250), ["gripper", "'tip_width'", "'tip_width_um'"]),
    ("marker typo", _set(("marker", "pitch"), 250), ["marker", "'pitch'", "'pitch_um'"]),
    ("sample typo", _set(("sample",), {"glass_z": {}}), ["sample", "'glass_z'", "'glass_z_um'"]),
    ("axis name typo", _two(_set(("axes", "stage.X"), {"controller": "mcs1", "channel": 9, "limits": [0, 1]}),
                            _drop(("axes", "stage.x"))),
     ["axes", "unknown axis 'stage.X'", "did you mean 'stage.x'"]),
    ("rotary kind on a manipulator axis", _set(("axes", "S.z", "kind"), "rotary"),
     ['axes."S.z".kind = \'rotary\'', "linear"]),
    ("unknown axis kind", _set(("axes", "S.y", "kind"), "spin"), ['axes."S.y".kind = \'spin\'', "linear, rotary"]),
    ("missing channel", _drop(("axes", "W.x", "channel")), ['axes."W.x"', "missing 'channel'"]),
    ("string channel", _set(("axes", "W.y", "channel"), "1"), ['axes."W.y".channel = \'1\'', "a whole number"]),
    ("negative channel", _set(("axes", "W.z", "channel"), -1), ['axes."W.z".channel = -1', "0 .. 99"]),
    ("boolean channel", _set(("axes", "W.z", "channel"), True), ['axes."W.z".channel = true', "a whole number"]),
    ("no such controller", _set(("axes", "stage.x", "controller"), "mcs2"),
     ['axes."stage.x".controller = \'mcs2\'', "no such controller", "mcs0, mcs1"]),
    ("direction 0", _set(("axes", "stage.y", "direction"), 0), ['axes."stage.y".direction = 0', "one of 1, -1"]),
    ("NaN timeout", _set(("controllers", 0, "timeout_s"), math.nan), ["controllers[0].timeout_s = nan s", "finite"]),
    ("sim unit the simulator lacks", _set(("controllers", 1, "sim_unit"), 7),
     ["controllers[1].sim_unit = 7", "one of 0, 1"]),
    ("keep-out of a manipulator without axes", _set(("keep_out", 0, "manipulator"), "E"),
     ["keep_out[0].manipulator = 'E'", "N, S, W"]),
    ("keep-out with two coordinates", _set(("keep_out", 1, "high"), [1, 2]),
     ["keep_out[1].high", "[x, y, z]"]),
    ("keep-out far away", _set(("keep_out", 1, "low"), [-1e9, -10000, -10000]),
     ["keep_out[1].low[0] = -1e+09 µm", "-2147483 .. 2147483 µm"]),
    ("keep-out not a table", _set(("keep_out", 2), "below the glass"), ["keep_out[2]", "a table", "a string"]),
    ("two cameras with one serial", _two(_set(("cameras", 0, "source"), "genicam"),
                                         _set(("cameras", 0, "serial"), "S1"),
                                         _set(("cameras", 1, "source"), "genicam"),
                                         _set(("cameras", 1, "serial"), "S1")),
     ["cameras[1].serial = 'S1'", "cameras[0]"]),
    ("a fractional marker row count", _set(("marker", "rows"), 2.5), ["marker.rows = 2.5", "a whole number"]),
    ("missing corner not a flag", _set(("marker", "missing_corner"), "no"),
     ["marker.missing_corner = 'no'", "true or false"]),
    ("jaw direction of no manipulator", _set(("marker", "jaw_heading_deg"), {"E": 0}),
     ["marker.jaw_heading_deg.E", "'E'", "N, S, W"]),
    ("jaw direction not a number", _set(("marker", "jaw_heading_deg"), {"N": "south"}),
     ["marker.jaw_heading_deg.N = 'south'"]),
    ("jaw directions not a table", _set(("marker", "jaw_heading_deg"), 90), ["marker.jaw_heading_deg = 90", "a table"]),
    ("a lens distorting by a hundred pixels", _set(("cameras", 0, "simulated", "radial_distortion_px"), 100),
     ["cameras[0].simulated.radial_distortion_px = 100 px", "-50 .. 50"]),
    ("glass height of no manipulator", _set(("sample",), {"glass_z_um": {"X": -300}}),
     ["sample.glass_z_um", "'X'", "N, S, W"]),
    ("gripper opening of a kilometre", _set(("gripper", "max_opening_um"), 1e9),
     ["gripper.max_opening_um = 1e+09 µm"]),
    ("a grasping section longer than the tip", _set(("gripper", "grasp_length_um"), 300),
     ["gripper.grasp_length_um = 300 µm", "longer than the tip (250 µm"]),
    ("zoom steps not whole", _set(("optics", "zoom_steps"), [0, 2000.5, 5000, 9000, 14000, 20000, 26000]),
     ["optics.zoom_steps[1] = 2000.5", "a whole number"]),
    ("optics on a controller's port", _two(_second_controller_on_the_first_port("/dev/ttyUSB0"),
                                           _set(("controllers", 1, "url"), "/dev/ttyUSB1"),
                                           _set(("optics", "url"), "/dev/ttyUSB0")),
     ["optics.url = '/dev/ttyUSB0'", "controllers[0] (mcs0)"]),
    ("name not a string", _set(("name",), 2), ["name = 2", "a string"]),
    ("a colour pixel format", _set(("cameras", 0, "pixel_format"), "BayerRG8"),
     ["cameras[0].pixel_format = 'BayerRG8'", "Mono8, Mono12, Mono12p"]),
    ("the simulated camera's old pixel_format key", _set(("cameras", 1, "simulated", "pixel_format"), "Mono12"),
     ["cameras[1].simulated", "move it to its [[cameras]] entry", "'Mono12'"]),
    ("unknown homing mode", _set(("optics", "home"), "sometimes"),
     ["optics.home = 'sometimes'", "auto, always, never"]),
    ("homing timeout of a day", _set(("optics", "home_timeout_s"), 86400), ["optics.home_timeout_s = 86400 s",
                                                                            "1 .. 600 s"]),
    ("an empty url", _set(("controllers", 0, "url"), ""), ["controllers[0].url", "empty"]),
]


@pytest.mark.parametrize("spoil, words", [c[1:] for c in BAD_PROFILES], ids=[c[0] for c in BAD_PROFILES])
def test_each_mistake_is_one_line_naming_the_field(spoil, words):
    data = fibrobot2()
    spoil(data)
    lines = problems_of(data)
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_every_problem_comes_in_one_pass():
    data = fibrobot2()
    data["axes"]["N.x"]["speeed"] = 5
    data["keep_out"][0]["manipulator"] = "n"
    data["controllers"][0]["baudrate"] = "fast"
    data["axes"]["stage.x"]["limits"] = [-1e12, 1e12]
    lines = problems_of(data)
    assert len(lines) == 5, lines  # the two limits are a line each
    assert any("speeed" in line for line in lines) and any("'n'" in line for line in lines)
    assert any("baudrate" in line for line in lines)
    assert sum('"stage.x".limits' in line for line in lines) == 2


def test_a_profile_error_is_bad_input():
    data = fibrobot2()
    data["layout"] = "side"
    with pytest.raises(BadInputError, match=r"P.toml: layout = 'side'.*stereo, top"):
        profile_from_mapping(data, SOURCE)


@pytest.mark.parametrize("path", sorted(RIGS.glob("*.toml")), ids=lambda p: p.name)
def test_every_builtin_profile_passes(path):
    profile = load_profile(path)
    assert profile.axes and profile.keep_out


def test_a_camera_s_pixel_format_is_one_key_that_the_simulated_camera_renders():
    data = fibrobot2()
    data["cameras"][0]["pixel_format"] = "Mono12p"
    data["cameras"][1]["pixel_format"] = "Mono8"
    profile = profile_from_mapping(data)
    assert [c.pixel_format for c in profile.cameras] == ["Mono12p", "Mono8"]
    assert [c.simulated.pixel_format for c in profile.cameras] == ["Mono12p", "Mono8"]
    assert [c.simulated.significant_bits for c in profile.cameras] == [12, 8]


def test_a_valid_profile_keeps_its_values():
    data = fibrobot2()
    data["axes"]["N.x"]["speed"] = 0.001  # the slowest the MCS can be sent: 1 nm/s
    data["axes"]["rotary"]["speed"] = 100  # the fastest: 1e8 micro-degrees/s
    data["controllers"][0]["baudrate"] = 9600
    profile = profile_from_mapping(data, SOURCE)
    assert profile.axis("N.x").speed == 0.001 and profile.axis("rotary").speed == 100.0
    assert profile.controllers[0].baudrate == 9600
    assert profile.keep_out[0].low == (-10000.0, -10000.0, -10000.0)


def test_a_minimal_real_profile_passes():
    """No axes, no keep-out zones: a profile naming its devices only is valid."""
    profile = profile_from_mapping({"name": "lab", "layout": "top", "controllers": [{"name": "mcs0", "url": "COM3"}],
                                    "cameras": [{"name": "top", "source": "replay", "path": "x"}]}, SOURCE)
    assert profile.axes == () and profile.keep_out == ()


def test_ports_are_compared_as_the_os_names_them():
    data = fibrobot2()
    data["controllers"][0].update(url="COM3")
    data["controllers"][1].update(url="com3")
    data["optics"]["url"] = "socket://LabHost:5000"
    for c in data["controllers"]:
        c.pop("sim_unit")
    (line,) = problems_of(data)
    assert "controllers[1].url = 'com3'" in line


@pytest.mark.parametrize("text, words", [
    ("name = \n", "not valid TOML"),
    ("name = 'a'\nname = 'b'\n", "not valid TOML"),
])
def test_a_file_that_is_not_toml_is_one_line(tmp_path, text, words):
    p = tmp_path / "bad.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ProfileError) as info:
        load_profile(p)
    assert len(str(info.value).splitlines()) == 1 and words in str(info.value) and str(p) in str(info.value)


def test_a_file_that_is_not_utf8_or_missing_is_one_line(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b"name = '\xe9'\n")
    with pytest.raises(ProfileError, match="not valid TOML|UTF-8"):
        load_profile(p)
    with pytest.raises(ProfileError, match="cannot read rig profile"):
        load_profile(tmp_path / "none.toml")


def test_the_mapping_is_not_changed():
    data = fibrobot2()
    before = copy.deepcopy(data)
    profile_from_mapping(data, SOURCE)
    assert data == before


def test_the_full_grid_and_the_jaw_directions_are_read():
    data = fibrobot2()
    assert profile_from_mapping(copy.deepcopy(data), SOURCE).marker.missing_corner  # today's grid by default
    data["marker"]["missing_corner"] = False
    data["marker"]["jaw_heading_deg"] = {"W": 10}  # N and S keep SPEC 1's directions
    data["cameras"][1]["simulated"]["radial_distortion_px"] = -3.5
    profile = profile_from_mapping(data, SOURCE)
    assert not profile.marker.missing_corner and len(profile.marker.local_dots()) == 12
    assert (profile.jaw_heading("N"), profile.jaw_heading("S"), profile.jaw_heading("W")) == (90.0, -90.0, 10.0)
    assert profile.cameras[1].simulated.radial_distortion_px == -3.5
    assert profile.cameras[0].simulated.radial_distortion_px == 0.0


def test_the_grasping_section_defaults_to_spec_8s_200_um_within_the_tip():
    data = fibrobot2()
    assert profile_from_mapping(data, SOURCE).gripper.grasp_length_um == 200.0
    del data["gripper"]["grasp_length_um"]
    assert profile_from_mapping(data, SOURCE).gripper.grasp_length_um == 200.0
    data["gripper"]["tip_width_um"] = 100  # a narrower tip grasps with the whole of itself
    assert profile_from_mapping(data, SOURCE).gripper.grasp_length_um == 100.0
