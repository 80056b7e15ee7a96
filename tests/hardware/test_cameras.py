"""Cameras: replay, the stage-aware simulated camera, the acquisition worker, GenICam detection."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import BadInputError, DeviceError, LimitError
from fibrobot_core.hardware.cameras import AcquisitionWorker, ReplayCamera
from fibrobot_core.hardware.genicam import GenICamCamera, genicam_status
from fibrobot_core.sim.camera import SimTopCamera
from fibrobot_core.sim.scene import random_fiber_scene
from tests.conftest import SAMPLE_IMAGE


def test_replay_camera_loops_over_images_and_videos(tmp_path):
    cam = ReplayCamera("replay", [str(SAMPLE_IMAGE), str(SAMPLE_IMAGE)])
    frames = [cam.grab() for _ in range(3)]
    assert [f.index for f in frames] == [1, 2, 3]
    assert frames[0].image.shape == (1028, 1228) and frames[0].image.dtype == np.uint8
    with pytest.raises(BadInputError, match="no images match"):
        ReplayCamera("replay", str(tmp_path / "*.png"))
    video = tmp_path / "run.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 9, (64, 48))
    for k in range(3):
        writer.write(np.full((48, 64, 3), 40 * k, np.uint8))
    writer.release()
    vcam = ReplayCamera("video", str(video))
    means = [vcam.grab().image.mean() for _ in range(4)]
    assert means[0] < means[1] < means[2] and means[3] == pytest.approx(means[0], abs=3)  # and it loops


def test_exposure_and_gain_are_validated():
    cam = ReplayCamera("replay", [str(SAMPLE_IMAGE)])
    cam.set_exposure_us(5000)
    assert cam.grab().exposure_us == 5000
    with pytest.raises(LimitError, match="exposure"):
        cam.set_exposure_us(0)
    with pytest.raises(LimitError, match="gain"):
        cam.set_gain_db(99)


def test_simulated_camera_follows_the_stage():
    scene = random_fiber_scene(4, n_fibers=3, field_um=(1800.0, 1400.0), length_um=(400.0, 800.0), min_gap_um=100.0)
    stage = [0.0, 0.0, 0.0]
    cam = SimTopCamera("top", scene, clock=VirtualClock(), um_per_px=2.0, stage=lambda: tuple(stage),
                       image_shape=(800, 1000))
    a = analyze_image(cam.grab().image, um_per_px=2.0)
    stage[0] = 100.0  # XY stage moves the sample 100 µm along x
    b = analyze_image(cam.grab().image, um_per_px=2.0)
    assert len(a.objects) == len(b.objects) == 3
    for oa, ob in zip(a.objects, b.objects):
        assert ob.bbox_px[0] - oa.bbox_px[0] == pytest.approx(50, abs=2)
    f1, f2 = cam.grab(), cam.grab()
    assert f2.timestamp_s - f1.timestamp_s == pytest.approx(1 / 9)  # the camera's frame rate, simulated time


def test_worker_keeps_the_newest_frame_and_counts_the_dropped():
    scene = random_fiber_scene(4, n_fibers=2, field_um=(800.0, 600.0), length_um=(200.0, 400.0))
    cam = SimTopCamera("top", scene, clock=VirtualClock(), um_per_px=2.0, image_shape=(300, 400))
    worker = AcquisitionWorker(cam)
    worker.start()
    try:
        deadline = time.monotonic() + 10
        while worker.grabbed < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        frame = worker.latest()
        assert frame is not None and frame.index >= 5
        assert worker.dropped >= 3  # nobody took the earlier ones
        assert worker.latest() is None or worker.latest().index > frame.index
    finally:
        worker.stop()


def test_missing_genicam_support_is_reported_not_crashed():
    problem = genicam_status(None)
    assert problem is not None and ("harvesters" in problem or ".cti" in problem)
    with pytest.raises(DeviceError):
        GenICamCamera("cam1", serial_number="123", cti_path="/nonexistent/VimbaGigETL.cti")


def test_tilted_views_of_a_lifted_fiber_disagree_along_rows_by_its_height():
    from fibrobot_core.sim.optics import fibrobot2_cameras
    from fibrobot_core.sim.scene import FiberModel, FiberScene

    x = np.linspace(-400.0, 400.0, 201)
    flat = FiberModel(np.column_stack([x, np.full_like(x, -150.0), np.full_like(x, 15.0)]), 30.0, np.full(201, 150.0))
    lifted = FiberModel(np.column_stack([x, np.full_like(x, 150.0), np.full_like(x, 115.0)]), 30.0, np.full(201, 150.0))
    scene = FiberScene((flat, lifted), (1000.0, 1000.0))
    west, east = fibrobot2_cameras(um_per_px=2.0, image_shape=(400, 600), seed=None)
    rows = {}
    for geometry in (west, east):
        cam = SimTopCamera("c", scene, clock=VirtualClock(), um_per_px=2.0, geometry=geometry,
                           image_shape=(400, 600), axis_um=(0.0, 0.0))
        objs = sorted(analyze_image(cam.grab().image, um_per_px=2.0).objects, key=lambda o: o.bbox_px[1])
        rows[geometry is west] = [np.mean(o.path_px[:, 0]) for o in objs]
    shift_flat = rows[True][0] - rows[False][0]
    shift_lifted = rows[True][1] - rows[False][1]
    # 100 µm more height: 2 x sin 15 deg x 100 / 2 = 25.9 px more disparity between the views
    assert abs(shift_flat - shift_lifted) == pytest.approx(2 * np.sin(np.radians(15)) * 100 / 2, abs=2.0)


def test_gripper_markers_show_only_under_the_calibration_light():
    from fibrobot_core.sim.markers import JawMarker

    light = [False]
    marker = JawMarker(origin_um=(900.0, 500.0, 0.0), heading_deg=20.0)
    scene = random_fiber_scene(4, n_fibers=1, field_um=(400.0, 300.0), length_um=(100.0, 150.0))
    cam = SimTopCamera("top", scene, clock=VirtualClock(), um_per_px=4.0, image_shape=(300, 400),
                       markers=lambda: [marker], calibration_light=lambda: light[0])
    dark = cam.grab().image
    light[0] = True
    lit = cam.grab().image
    u, v = (marker.designated_um()[:2] / 4.0).round().astype(int)
    face_u, face_v = (marker.face_um()[0, :2] / 4.0 + [8, 8]).round().astype(int)
    assert dark[v, u] < 30 and dark[face_v, face_u] < 30  # invisible without the calibration light
    assert lit[face_v, face_u] > 150 and lit[v, u] < 80  # bright jaw face, dark dot
    assert len(marker.dots_um()) == 3 * 4 - 1  # the missing corner is the orientation mark


def test_a_genicam_camera_reports_its_model_and_serial_from_its_node_map():
    """SFNC's DeviceModelName and DeviceSerialNumber; older Allied Vision GigE firmware names the serial
    DeviceID; a camera that reports none cannot have its calibrations checked, and is refused."""
    from types import SimpleNamespace

    from fibrobot_core.hardware.genicam import device_identity

    class Nodes:
        def __init__(self, **features):
            for k, v in features.items():
                setattr(self, k, SimpleNamespace(value=v))

        def __getattr__(self, name):  # a feature the camera lacks: GenICam raises
            raise AttributeError(name)

    assert device_identity(Nodes(DeviceModelName="Manta G-504B", DeviceSerialNumber="50-0536900001 "), "c") == \
        ("Manta G-504B", "50-0536900001")
    assert device_identity(Nodes(DeviceModelName="Manta G-504B", DeviceID="50-0536900002"), "c")[1] == \
        "50-0536900002"
    with pytest.raises(DeviceError, match="camera 1: the camera reports no serial number"):
        device_identity(Nodes(DeviceModelName="Manta G-504B", DeviceSerialNumber=""), "camera 1")


def test_a_replay_camera_reports_the_recorded_camera_s_serial_if_given():
    assert (ReplayCamera("c", [str(SAMPLE_IMAGE)]).serial, ReplayCamera("c", [str(SAMPLE_IMAGE)], serial="A1").serial) \
        == ("", "A1")


def test_every_camera_reports_its_pixel_format_and_significant_bits():
    """The analysis of live frames takes their significant bits from the camera's pixel format."""
    replay = ReplayCamera("replay", [str(SAMPLE_IMAGE)])
    assert replay.pixel_format == "Mono8" and replay.significant_bits == 8
    from fibrobot_core.hardware.profile_specs import SimulatedCameraSpec

    scene = random_fiber_scene(1, n_fibers=2)
    mono12 = SimTopCamera("top", scene, clock=VirtualClock(), um_per_px=4.0, image_shape=(64, 80),
                          sensor=SimulatedCameraSpec(pixel_format="Mono12"))
    assert mono12.pixel_format == "Mono12" and mono12.significant_bits == 12
    assert SimTopCamera("ideal", scene, clock=VirtualClock(), um_per_px=4.0, image_shape=(64, 80)).significant_bits == 8
    replay.pixel_format = "BayerRG8"  # not a monochrome format: said, never guessed
    with pytest.raises(BadInputError, match="monochrome"):
        _ = replay.significant_bits
