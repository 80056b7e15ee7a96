"""The GenICam camera driver against a simulated GigE Vision device behind harvesters' interface (its
node map, a software trigger, buffers with the device's timestamps): the pixel format set and read
back, Mono12p unpacked, frames' exposure start on the rig's clock."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import DeviceError
from fibrobot_core.hardware.genicam import GenICamCamera
from fibrobot_core.hardware.pixel_formats import pack_mono12p, unpack_mono12p
from fibrobot_core.sim.genicam_device import SimGenICamDevice

SHAPE = (6, 8)


def ramp12() -> np.ndarray:
    return (np.arange(SHAPE[0] * SHAPE[1], dtype=np.uint16).reshape(SHAPE) * 85) % 4096


def test_mono12p_packs_two_pixels_in_three_bytes_low_bits_first():
    """PFNC Mono12p: pixel 0 = byte 0 | (byte 1 & 0x0F) << 8, pixel 1 = byte 1 >> 4 | byte 2 << 4."""
    raw = np.array([0x21, 0x43, 0x65], dtype=np.uint8)
    assert unpack_mono12p(raw, 2, 1).tolist() == [[0x321, 0x654]]
    image = ramp12()
    assert np.array_equal(unpack_mono12p(pack_mono12p(image), SHAPE[1], SHAPE[0]), image)
    with pytest.raises(DeviceError, match="Mono12p frame of 5 bytes, expected 72"):
        unpack_mono12p(np.zeros(5, np.uint8), SHAPE[1], SHAPE[0])


@pytest.mark.parametrize("fmt, dtype, top", [("Mono8", np.uint8, 255), ("Mono12", np.uint16, 4095),
                                             ("Mono12p", np.uint16, 4095)])
def test_the_profile_s_pixel_format_is_set_on_the_camera_and_read_back(fmt, dtype, top):
    clock = VirtualClock(100.0)
    device = SimGenICamDevice(clock, serial="50-0536900001", shape=SHAPE, source=ramp12,
                              formats=("Mono8", "Mono12", "Mono12p"))
    cam = GenICamCamera.on_acquirer("camera 1", device, serial_number="50-0536900001", pixel_format=fmt, clock=clock)
    try:
        assert device.node_map.PixelFormat.value == fmt and cam.pixel_format == fmt
        assert cam.significant_bits == (8 if fmt == "Mono8" else 12)
        frame = cam.grab()
        assert frame.image.dtype == dtype and frame.image.shape == SHAPE
        expected = ramp12() >> 4 if fmt == "Mono8" else ramp12()
        assert np.array_equal(frame.image, expected) and frame.image.max() <= top
    finally:
        cam.close()


def test_a_pixel_format_the_camera_does_not_offer_is_refused_in_one_line():
    clock = VirtualClock()
    device = SimGenICamDevice(clock, serial="S1", shape=SHAPE, source=ramp12, formats=("Mono8", "Mono12Packed"))
    with pytest.raises(DeviceError, match=r"camera 2: the camera does not offer pixel format Mono12p \(it offers "
                                          r"Mono8, Mono12Packed\): change \[\[cameras\]\] pixel_format"):
        GenICamCamera.on_acquirer("camera 2", device, serial_number="S1", pixel_format="Mono12p", clock=clock)
    assert device.destroyed  # nothing left open


def test_a_camera_that_does_not_keep_the_format_is_refused():
    clock = VirtualClock()
    device = SimGenICamDevice(clock, serial="S1", shape=SHAPE, source=ramp12, formats=("Mono8", "Mono12"))
    device.node_map.PixelFormat.ignores_writes = True  # a camera that says it offers Mono12 and stays at Mono8
    with pytest.raises(DeviceError, match="camera 1: pixel format Mono12 set, the camera reads back Mono8"):
        GenICamCamera.on_acquirer("camera 1", device, serial_number="S1", pixel_format="Mono12", clock=clock)


def test_a_software_triggered_camera_exposes_when_asked_and_stamps_the_trigger_time():
    clock = VirtualClock(50.0)
    device = SimGenICamDevice(clock, serial="S1", shape=SHAPE, source=ramp12, formats=("Mono8",))
    cam = GenICamCamera.on_acquirer("camera 1", device, serial_number="S1", pixel_format="Mono8", clock=clock)
    try:
        assert cam.triggered and device.node_map.TriggerMode.value == "On"
        assert device.node_map.TriggerSource.value == "Software"
        clock.sleep(3.0)  # nothing is exposed meanwhile: the camera waits for its trigger
        assert device.exposures == 0
        frame = cam.grab()
        assert device.exposures == 1
        assert frame.exposure_start_s == pytest.approx(53.0, abs=1e-3)  # on the rig's clock
        assert frame.timestamp_s > frame.exposure_start_s  # delivered after its exposure and transfer
    finally:
        cam.close()


def test_a_free_running_camera_s_timestamps_are_mapped_to_the_rig_s_clock():
    """Without a software trigger the device's own clock (ticks since its power-up) is latched against
    the host's at opening; each buffer's timestamp is its exposure start on the rig's clock."""
    clock = VirtualClock(50.0)
    device = SimGenICamDevice(clock, serial="S1", shape=SHAPE, source=ramp12, formats=("Mono8",), trigger=False,
                              device_clock_offset_s=-37.5, frame_period_s=0.1)
    cam = GenICamCamera.on_acquirer("camera 1", device, serial_number="S1", pixel_format="Mono8", clock=clock)
    try:
        assert not cam.triggered
        cam.grab()
        clock.sleep(1.03)
        frame = cam.grab()
        assert frame.exposure_start_s == pytest.approx(device.delivered_exposure_starts[-1], abs=1e-6)
        assert 49.0 < frame.exposure_start_s < clock.now()
        assert cam.dropped == 9  # the second's frames before the newest were sent and never fetched
    finally:
        cam.close()
