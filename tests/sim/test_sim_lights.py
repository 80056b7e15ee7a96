"""The simulated rig's lights: the real drivers talk to the simulated LED
controller (or DAQ), and the cameras see what those devices give, not what
the driver remembers; a calibration's switch to the calibration light
reaches the device."""

from __future__ import annotations

import tomllib
from importlib.resources import files

import numpy as np
import pytest

from fibrobot_core.calibration.run import CalibrationRun
from fibrobot_core.hardware.profile import profile_from_mapping, with_ideal_cameras
from fibrobot_core.station.bench import open_bench


def builtin_document() -> dict:
    return tomllib.loads((files("fibrobot_core.hardware") / "rigs" / "fibrobot2_sim.toml").read_text())


@pytest.fixture(scope="module")
def bench():
    b = open_bench(with_ideal_cameras(profile_from_mapping(builtin_document(), "fibrobot2_sim.toml")), zoom=2.0)
    yield b
    b.close()


def mean_grey(bench) -> float:
    """How bright the fibers are in the first view: its brightest 0.5 % above its median (the ideal
    camera's background is dark and even, whatever the backlight)."""
    image = bench.cameras[0].grab().image.astype(float)
    return float(np.percentile(image, 99.5) - np.median(image))


def test_a_calibrations_light_switch_reaches_the_led_controller(bench):
    led = bench.simulation.devices.led_controller
    rig = bench.rig
    assert led.output_fraction(0) == 1.0 and led.output_fraction(1) == 0.0  # opened for imaging
    sent = len(led.received)
    CalibrationRun(bench, "N").prepare()  # what a calibration does first: backlight off, calibration light on
    assert led.received[sent:sent + 3] == ["bp 0 0", "e?", "o 0 0"]
    assert "bp 1 100" in led.received[sent:] and "o 1 1" in led.received[sent:]
    assert led.output_fraction(0) == 0.0 and led.output_fraction(1) == 1.0
    assert not led.lit[0] and led.lit[1]
    # the views show the jaws' markers under the calibration light: the sim's light, as its device gives it
    assert bench.simulation.light_level("calibration") == 1.0 and bench.simulation.light_level("backlight") == 0.0
    rig.calibration_light.set_intensity_percent(0.0)
    rig.backlight.set_intensity_percent(100.0)
    assert led.output_fraction(0) == 1.0 and led.output_fraction(1) == 0.0


def test_the_cameras_render_the_devices_light_not_the_drivers_memory(bench):
    led = bench.simulation.devices.led_controller
    rig = bench.rig
    rig.backlight.set_intensity_percent(100.0)
    full = mean_grey(bench)
    rig.backlight.set_intensity_percent(25.0)
    quarter = mean_grey(bench)
    assert quarter < 0.6 * full
    # someone switches the LED off at the controller: the driver still says 25 %, the views go dark
    led.lit[0] = False
    assert rig.backlight.intensity_percent == 25.0
    dark = mean_grey(bench)
    assert dark < quarter
    rig.backlight.set_intensity_percent(100.0)  # the next set switches it on again
    assert led.lit[0] and mean_grey(bench) == pytest.approx(full, rel=0.05)


def test_a_daq_backlight_drives_the_simulated_cameras():
    doc = builtin_document()
    doc["lights"]["backlight"] = {"driver": "nidaqmx", "device": "sim", "channel": "ao0", "min_volts": 0.0,
                                  "max_volts": 10.0}
    b = open_bench(with_ideal_cameras(profile_from_mapping(doc, "daq.toml")), zoom=2.0)
    try:
        daq = b.simulation.devices.daq
        assert daq.volts["sim/ao0"] == 10.0  # the rig asked for full light: 10 V
        full = mean_grey(b)
        # the LED driver's input is full at 5 V: 50 % of this profile's 0 .. 10 V is still full light
        b.rig.backlight.set_intensity_percent(50.0)
        assert daq.volts["sim/ao0"] == pytest.approx(5.0)
        assert mean_grey(b) == pytest.approx(full, rel=0.05)
        b.rig.backlight.set_intensity_percent(20.0)  # 2 V: 40 % of the LED's light
        assert b.simulation.light_level("backlight") == pytest.approx(0.4)
        assert mean_grey(b) < 0.7 * full
    finally:
        b.close()
    assert np.isfinite(full)
