"""Frames exposed after the last move settled, and stereo pairs taken within the tolerance: against the
simulated cameras (free-running: a frame delivered right after a move was exposed during it) and the
simulated rig's moves."""

from __future__ import annotations

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.cameras import StaleFrames
from fibrobot_core.hardware.frame_sync import OutOfSync, SyncParams, settled_views
from fibrobot_core.sim.camera import SimTopCamera
from fibrobot_core.sim.scene import random_fiber_scene

SCENE = random_fiber_scene(4, n_fibers=2, field_um=(800.0, 600.0), length_um=(200.0, 400.0))


def camera(clock, name="top", **kw):
    return SimTopCamera(name, SCENE, clock=clock, um_per_px=2.0, image_shape=(120, 160), transfer_s=0.03, **kw)


def test_a_frame_exposed_before_the_move_ended_is_discarded_and_counted_stale():
    """Frames every 1/9 s, delivered 50 ms after their exposure starts: right after a move ends the
    newest frame delivered was exposed before it ended."""
    clock, other_clock = VirtualClock(), VirtualClock()
    cam, same = camera(clock), camera(other_clock)
    cam.grab(), same.grab()
    clock.sleep(1.0)  # a move, meanwhile
    other_clock.sleep(1.0)
    settled = clock.now()
    assert same.grab().exposure_start_s < settled  # what a plain grab gets
    frame = cam.grab_after(settled)
    assert frame.exposure_start_s >= settled
    assert cam.stale == 1  # the frame exposed during the move, discarded
    assert cam.dropped == 8  # the second's frames at 9 Hz before it, never fetched
    assert cam.grab_after(settled).exposure_start_s > frame.exposure_start_s and cam.stale == 1


def test_a_camera_whose_frames_never_come_after_the_settle_is_refused_in_one_line():
    clock = VirtualClock()
    cam = camera(clock)
    with pytest.raises(StaleFrames, match=r"top: no frame exposed after the last move settled \(at 1000.000 s\) "
                                          r"in 3 frames"):
        cam.grab_after(1000.0, max_stale=2)  # a time the camera's clock will not reach in three frames
    assert cam.stale == 3


def test_a_stereo_pair_in_step_is_taken_and_one_out_of_sync_is_retaken_then_refused():
    clock = VirtualClock()
    west, east = camera(clock, "west"), camera(clock, "east", phase_s=0.02)
    views = settled_views([west, east], clock.now())
    assert abs(views[0].exposure_start_s - views[1].exposure_start_s) == pytest.approx(0.02, abs=1e-9)
    # 60 ms apart at 9 Hz: the nearest frames of the two are 51 ms or 60 ms apart, never within 50 ms
    clock2 = VirtualClock()
    west, east = camera(clock2, "west"), camera(clock2, "east", phase_s=0.06)
    with pytest.raises(OutOfSync, match=r"west, east: the two views were exposed 5\d ms apart, also when retaken "
                                        r"\(at most 50 ms\)"):
        settled_views([west, east], clock2.now())
    assert west.grabbed + east.grabbed == 3  # one of them retaken once
    wide = settled_views([west, east], clock2.now(), params=SyncParams(pair_tolerance_ms=70.0))
    assert abs(wide[0].exposure_start_s - wide[1].exposure_start_s) <= 0.07


def test_after_a_move_of_the_simulated_rig_its_views_are_exposed_after_the_move_ended():
    from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
    from fibrobot_core.station.bench import open_bench

    bench = open_bench(with_ideal_cameras(load_profile()), zoom=2.0)
    try:
        bench.views()
        before = sum(c.stale for c in bench.cameras)
        bench.rig.axes["stage.x"].move_to_um(300.0).wait()
        ended = bench.rig.motion.settled_s
        assert ended == pytest.approx(bench.clock.now())
        views = bench.views()
        assert all(f.exposure_start_s >= ended for f in views)
        assert sum(c.stale for c in bench.cameras) == before + 2  # each camera's frame exposed during the move
        assert bench.frame_counts()["camera 1"]["stale"] >= 1
    finally:
        bench.close()


def test_a_frame_decided_on_is_exposed_after_the_last_light_change():
    """The calibration light switched on: a view taken next is not one exposed before it (a dark marker)."""
    from fibrobot_core.hardware.profile import load_profile
    from fibrobot_core.sim.rig import SimulatedRig

    sim = SimulatedRig(profile=load_profile())
    try:
        sim.rig.calibration_light.set_intensity_percent(100.0)
        switched = sim.clock.now()
        assert sim.rig.motion.settled_s >= switched
    finally:
        sim.close()


def test_the_live_views_grabs_beside_a_procedure_never_split_its_stereo_pairs():
    """The GUI's live view grabs the cameras on its own thread while a procedure (a calibration run)
    takes its pairs: on the unpaced virtual clock every grab of the live view moves a free-running
    camera's frame counter on, so a pair split by them is a frame period (111 ms) apart.  The bench
    takes a pair whole."""
    import threading

    from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
    from fibrobot_core.station.bench import open_bench

    bench = open_bench(with_ideal_cameras(load_profile()), zoom=2.0)
    stop = threading.Event()
    live_frames = []

    def live_view():
        while not stop.is_set():
            taken = bench.live_frames()  # (None while a pair is being taken: the live view skips that tick)
            if taken is not None:
                live_frames.append(taken[0])

    viewer = threading.Thread(target=live_view, daemon=True)
    try:
        viewer.start()
        spreads = []
        for _ in range(40):
            frames = bench.views()
            spreads.append(frames[1].exposure_start_s - frames[0].exposure_start_s)
        assert live_frames  # the live view ran beside the pairs
        assert max(abs(s) for s in spreads) <= 0.050
    finally:
        stop.set()
        viewer.join(5)
        bench.close()
