"""Capturing the flat field of the imaging setup: each camera's dark frame
(backlight and calibration light off) and backlight frame (backlight on at
its setting, no sample in view), each the mean of several frames so that
the sensor's noise averages out and its fixed pattern (hot pixels, the
light's unevenness, dust) stays.

The backlight frame must show no sample.  On a real rig the operator takes
the sample away and says so (``sample_removed``); on the simulated rig the
simulator's operator does (:meth:`SimulatedRig.take_sample_away`) and puts
it back after, so the procedure is the same and nothing moves.  The lights
are put back as they were, whatever happens.
"""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from fibrobot_core.automation.flat_field_store import TIME_FORMAT
from fibrobot_core.errors import BadInputError
from fibrobot_core.vision.illumination import FlatField

FRAMES_PER_CAPTURE = 8  # the mean of 8 frames: the noise down to 35 %, a second at the camera's 9 fps


def mean_frames(cameras, n: int, since_s: float = float("-inf")) -> list[np.ndarray]:
    """Each camera's mean of ``n`` frames, in its frames' dtype (rounded); the first exposed at or after
    ``since_s`` (the last light change: none exposed before it is averaged in)."""
    out = []
    for cam in cameras:
        first = cam.grab_after(since_s).image
        total = first.astype(np.float64)
        for _ in range(n - 1):
            total += cam.grab().image
        out.append(np.rint(total / n).astype(first.dtype))
    return out


def capture_dark(bench, n: int = FRAMES_PER_CAPTURE) -> list[np.ndarray]:
    """Each camera's dark frame: every light off (the sensor's offset and hot pixels only)."""
    rig = bench.rig
    lights = (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent)
    try:
        rig.backlight.set_intensity_percent(0.0)
        rig.calibration_light.set_intensity_percent(0.0)
        with bench.acquisition:  # the live view's grabs not among them
            return mean_frames(bench.cameras, n, bench.rig.motion.settled_s)
    finally:
        rig.backlight.set_intensity_percent(lights[0])
        rig.calibration_light.set_intensity_percent(lights[1])


def capture_backlight(bench, n: int = FRAMES_PER_CAPTURE, *, sample_removed: bool = False) -> list[np.ndarray]:
    """Each camera's backlight frame: the backlight at its setting, the calibration light off, no
    sample (a real rig's operator has removed it: ``sample_removed``; the simulator takes it away)."""
    rig, sim = bench.rig, bench.simulation
    if sim is None and not sample_removed:
        raise BadInputError("the backlight frame must show no sample: take the sample off the stage, then "
                            "capture the backlight frame (and put it back after)")
    if rig.backlight.intensity_percent <= 0:
        raise BadInputError("the backlight is off: set it as for the analysis (Exposure and light), then capture")
    calibration_light = rig.calibration_light.intensity_percent
    try:
        rig.calibration_light.set_intensity_percent(0.0)
        if sim is not None:
            sim.take_sample_away()
        with bench.acquisition:  # the live view's grabs not among them
            return mean_frames(bench.cameras, n, bench.rig.motion.settled_s)
    finally:
        if sim is not None:
            sim.take_sample_away(False)
        rig.calibration_light.set_intensity_percent(calibration_light)


def flat_fields_of(darks: list[np.ndarray], backlights: list[np.ndarray]) -> list[FlatField]:
    if len(darks) != len(backlights):
        raise BadInputError("capture the dark and the backlight frames of every camera")
    return [FlatField(dark=d, backlight=b) for d, b in zip(darks, backlights)]


def now_utc() -> str:
    return datetime.now(UTC).strftime(TIME_FORMAT)
