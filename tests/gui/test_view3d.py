"""The 3D view: the grippers' jaws where the calibration puts the live tips, the sample holder on the glass,
camera presets oriented like the camera images, and cheap, throttled live updates."""

from __future__ import annotations

import time

import numpy as np
import pytest

IMAGE_SHAPE = (2056, 2452)


@pytest.fixture
def frames(stereo_calibration):
    from fibrobot_core.automation.frames import RigFrames
    from fibrobot_core.calibration.store import CalibrationStore
    from fibrobot_core.hardware.profile import builtin_profile, load_profile

    store = CalibrationStore(stereo_calibration)
    return RigFrames.from_calibrations({m: store.latest(m) for m in "NSW"}, load_profile(builtin_profile("bond")))


@pytest.fixture
def view(qtbot, frames):
    from fibrobot_gui.widgets.view3d import View3D

    v = View3D()
    qtbot.addWidget(v)
    v.resize(430, 400)
    v.show()
    pytest.importorskip("vtk")
    assert v.available, v.reason  # VTK is there: the view must work (offscreen: OSMesa)
    v.set_rig(frames, IMAGE_SHAPE)
    return v


def _positions(**extra):
    p = {"N.x": -200.0, "N.y": 1500.0, "N.z": 300.0, "S.x": -150.0, "S.y": 1200.0, "S.z": 250.0,
         "W.x": 100.0, "W.y": 800.0, "W.z": 400.0, "gripper.N": 300.0, "gripper.S": 0.0, "gripper.W": 600.0}
    p.update(extra)
    return p


def test_the_jaws_sit_where_the_calibration_maps_each_live_tip(view, frames):
    from fibrobot_gui.widgets.scene3d_geometry import jaw_poses
    from fibrobot_gui.widgets.view3d import JAW_THICKNESS_UM

    positions = _positions()
    assert view.show_jaws(jaw_poses(frames, positions))
    for g in "NSW":
        own = np.array([positions[f"{g}.{a}"] for a in "xyz"])
        tip_n = frames.transfer(frames[g].tip_um(own), g, "N")[0]
        marker_n = frames.transfer(own, g, "N")[0]
        drawn = view.jaw_tip_positions_um(g)  # read off the actors' matrices
        assert np.linalg.norm(drawn.mean(axis=0) - tip_n) < 1.0, g  # the grip point between the jaws
        gap = np.linalg.norm(drawn[1] - drawn[0])
        assert gap == pytest.approx(positions[f"gripper.{g}"] + JAW_THICKNESS_UM, abs=1.0)  # opened as the gripper is
        # each jaw lies along the approach (marker dot -> tip, as the calibration gives it), ending at its tip
        m = view.jaw_actors[g][0].GetUserMatrix()
        along = view.from_display(np.array([[m.GetElement(r, 0) for r in range(3)]]))[0]
        expected = (tip_n - marker_n) / np.linalg.norm(tip_n - marker_n)
        assert np.dot(along, expected) > 0.9999, g
    # a jog of S moves only S's jaws, by as much as the calibration maps the move to
    before_n = view.jaw_tip_positions_um("N")
    moved = _positions(**{"S.x": -150.0 + 250.0})
    assert view.show_jaws(jaw_poses(frames, moved))
    own = np.array([moved[f"S.{a}"] for a in "xyz"])
    assert np.linalg.norm(view.jaw_tip_positions_um("S").mean(axis=0)
                          - frames.transfer(frames["S"].tip_um(own), "S", "N")[0]) < 1.0
    assert np.allclose(view.jaw_tip_positions_um("N"), before_n)


def test_live_jaw_updates_move_actors_and_render_at_most_twice_a_second(view, frames, qtbot):
    from fibrobot_gui.widgets.scene3d_geometry import jaw_poses

    view.show_jaws(jaw_poses(frames, _positions()))
    qtbot.waitUntil(lambda: not view._render_timer.isActive(), timeout=2000)
    actors_before = view.renderer.GetActors().GetNumberOfItems()
    renders = view.renders
    t0 = time.perf_counter()
    worst = 0.0
    for k in range(20):  # positions at 40 Hz for half a second
        t = time.perf_counter()
        view.show_jaws(jaw_poses(frames, _positions(**{"N.x": -200.0 + 10.0 * (k + 1)})))
        worst = max(worst, time.perf_counter() - t)
        qtbot.wait(25)
    elapsed = time.perf_counter() - t0
    assert worst < 0.05  # the UI thread is never held up by an update: no render inside it
    assert view.renderer.GetActors().GetNumberOfItems() == actors_before  # moved, not rebuilt
    assert view.renders - renders <= 1 + int(elapsed / view.RENDER_INTERVAL_S)
    qtbot.waitUntil(lambda: not view._render_timer.isActive(), timeout=2000)
    assert view.renders > renders  # the last position is drawn
    settled = view.renders
    view.show_jaws(jaw_poses(frames, _positions(**{"N.x": -200.0 + 200.0})))  # nothing moved
    qtbot.wait(700)
    assert view.renders == settled


def test_the_top_and_camera_presets_show_the_images_orientation(view, frames):
    """u to the right and v down on the screen, as in the camera views, and what is higher nearer the
    viewer (no mirrored depth)."""
    from fibrobot_core.calibration.triangulation import backproject_to_plane

    f = frames["N"]
    for preset, k in (("top", 0), ("camera 1", 0), ("camera 2", 1)):
        view.preset(preset)
        uv = np.array([[1000.0, 900.0], [1400.0, 900.0], [1000.0, 1300.0]])
        pts = backproject_to_plane(f.matrices[k], uv, f.glass_z_um)
        screen = view.world_to_screen(pts)  # VTK's display: x right, y up
        du, dv = screen[1] - screen[0], screen[2] - screen[0]
        assert du[0] > 10 and abs(du[1]) < 0.2 * du[0], (preset, du)  # u grows to the right
        assert dv[1] < -10 and abs(dv[0]) < 0.2 * -dv[1], (preset, dv)  # v grows downwards
    view.preset("top")
    cam = np.array(view.renderer.GetActiveCamera().GetPosition())
    low, high = view.to_display(np.array([[0.0, 1000.0, f.glass_z_um], [0.0, 1000.0, f.glass_z_um + 400.0]]))
    assert np.linalg.norm(high - cam) < np.linalg.norm(low - cam)  # higher is nearer the viewer


def test_the_sample_holder_is_a_translucent_slide_whose_top_is_the_glass(view, frames):
    b = view.holder_actor.GetBounds()
    lo = view.from_display(np.array([[b[0], b[2], b[4]]]))[0]
    hi = view.from_display(np.array([[b[1], b[3], b[5]]]))[0]
    top, bottom = max(lo[2], hi[2]), min(lo[2], hi[2])
    assert top == pytest.approx(frames["N"].glass_z_um, abs=0.01)  # VTK keeps float32
    assert top - bottom >= 500.0  # a slide, not a sheet
    assert view.holder_actor.GetProperty().GetOpacity() < 0.5
    xy_lo, xy_hi = np.minimum(lo, hi)[:2], np.maximum(lo, hi)[:2]
    for k in range(2):  # under all of each camera's field
        corners = frames.field_on_glass("N", IMAGE_SHAPE, k)[:, :2]
        assert np.all(corners > xy_lo) and np.all(corners < xy_hi)
    assert view.rendered_pixels() > 1000


def test_a_trajectory_in_a_manipulators_own_frame_hides_the_scene_until_cleared(view, frames):
    from fibrobot_gui.widgets.scene3d_geometry import jaw_poses

    view.show_jaws(jaw_poses(frames, _positions()))
    pts = np.array([[0.0, 0.0, 0.0], [500.0, 0.0, 0.0], [500.0, 500.0, 100.0]])
    view.show_trajectory(pts, pts[:2] + 50.0, label="W's own frame", common_frame=False)
    assert len(view.trajectory_actors) == 2 and view.label.GetInput() == "W's own frame"
    assert not view.holder_actor.GetVisibility() and not view.jaw_actors["N"][0].GetVisibility()
    drawn = view.trajectory_actors[0].GetMapper().GetInput().GetPoints()
    back = view.from_display(np.array([drawn.GetPoint(i) for i in range(drawn.GetNumberOfPoints())]))
    assert np.allclose(back, pts)
    view.clear_trajectory()
    assert not view.trajectory_actors and view.holder_actor.GetVisibility() and view.jaw_actors["N"][0].GetVisibility()


@pytest.fixture
def window(open_window):
    return open_window(311)


def test_in_the_application_the_jaws_follow_the_simulated_grippers(window, qtbot):
    """The drawn jaws' grip point against where the simulator really has each tip (N's frame)."""
    view = window.view3d
    if not view.available:
        pytest.skip(view.reason)
    qtbot.waitUntil(lambda: set(view.poses) == {"N", "S", "W"}, timeout=10000)
    sim = window.session.station.bench.simulation
    for g in "NSW":
        truth = sim.truth_in_manipulator_frame("N", sim.true_tip_um(g))
        assert np.linalg.norm(view.jaw_tip_positions_um(g).mean(axis=0) - truth) < 10.0, g


def test_fibrobot_one_with_its_single_top_camera(qtbot, top_calibration):
    """One camera looking straight down (the wet mode): the same orientation and jaw placement."""
    from fibrobot_core.automation.frames import RigFrames
    from fibrobot_core.calibration.store import CalibrationStore
    from fibrobot_core.calibration.triangulation import backproject_to_plane
    from fibrobot_core.hardware.profile import builtin_profile, load_profile
    from fibrobot_gui.widgets.scene3d_geometry import jaw_poses
    from fibrobot_gui.widgets.view3d import View3D

    store = CalibrationStore(top_calibration)
    frames = RigFrames.from_calibrations({m: store.latest(m) for m in "NS"}, load_profile(builtin_profile("wet")))
    v = View3D()
    qtbot.addWidget(v)
    v.resize(430, 400)
    v.show()
    pytest.importorskip("vtk")
    assert v.available, v.reason
    v.set_rig(frames, IMAGE_SHAPE)
    positions = _positions()
    v.show_jaws(jaw_poses(frames, positions))
    for g in "NS":
        own = np.array([positions[f"{g}.{a}"] for a in "xyz"])
        tip_n = frames.transfer(frames[g].tip_um(own), g, "N")[0]
        assert np.linalg.norm(v.jaw_tip_positions_um(g).mean(axis=0) - tip_n) < 1.0
    for preset in ("top", "camera 1", "camera 2"):  # no second camera: its preset still works
        v.preset(preset)
    v.preset("top")
    f = frames["N"]
    pts = backproject_to_plane(f.matrices[0], np.array([[1000.0, 900.0], [1400.0, 900.0], [1000.0, 1300.0]]),
                               f.glass_z_um)
    screen = v.world_to_screen(pts)
    assert screen[1][0] - screen[0][0] > 10 and screen[2][1] - screen[0][1] < -10


def _axis_on_screen(view, axis) -> tuple[np.ndarray, np.ndarray]:
    """An axis actor's two ends in the render window's pixels."""
    ends = []
    for c in (axis.GetPositionCoordinate(), axis.GetPosition2Coordinate()):
        ends.append(np.array(c.GetComputedDisplayValue(view.renderer), dtype=float))
    return ends[0], ends[1]


@pytest.mark.parametrize("size", [(430, 400), (330, 250), (250, 180)])
def test_the_axes_labels_have_room_at_every_size(view, qtbot, size):
    """x and y along the glass with as many labels as fit (never run together), inside the view; no z
    axis seen end-on with its labels piled up in the middle (issue 18)."""
    fiber = np.column_stack([np.linspace(-200.0, 1000.0, 40), np.linspace(800.0, 2700.0, 40), np.full(40, -150.0)])
    view.show_scene([(fiber, 20.0, "fiber")], {"N": fiber[5], "S": fiber[30]}, -150.0)
    view.resize(*size)
    for preset in ("top", "camera 1", "camera 2"):
        view.preset(preset)
        qtbot.wait(50)
        view._render_now()
        w, h = view.window.GetSize()
        assert not view.axes.GetZAxisVisibility()
        shown = 0
        for axis, visible in ((view.axes.GetXAxisActor2D(), view.axes.GetXAxisVisibility()),
                              (view.axes.GetYAxisActor2D(), view.axes.GetYAxisVisibility())):
            if not visible:
                continue
            shown += 1
            a, b = _axis_on_screen(view, axis)
            n = axis.GetNumberOfLabels()
            assert np.linalg.norm(b - a) / (n - 1) >= 45, (preset, size, n, a, b)  # a 5-digit label's room
            for p in (a, b):
                assert 20 <= p[0] <= w - 20 and 20 <= p[1] <= h - 20, (preset, size, p, (w, h))  # labels inside
        assert shown == 2, (preset, size)
