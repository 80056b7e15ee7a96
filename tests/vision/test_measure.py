"""Length and width measured on the sub-pixel centerline and edges (issue 15,
Deliver 4), against the simulator's ground truth: the fiber as drawn, tip to
tip with its rounded ends, and the drawn band's width."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import FiberModel, FiberScene
from fibrobot_core.vision.params import MeasureParams

UM = 2.24  # µm per pixel (2X zoom)
SHAPE = (420, 420)


def fiber_scene(points_um: np.ndarray, width_um: float, brightness: float = 120.0) -> FiberScene:
    n = len(points_um)
    fiber = FiberModel(np.column_stack([points_um, np.full(n, width_um / 2)]), width_um, np.full(n, brightness))
    return FiberScene(fibers=(fiber,), field_um=(SHAPE[1] * UM, SHAPE[0] * UM))


def straight(angle_deg: float, length_um: float, width_um: float, offset_px=(0.3, 0.6)) -> FiberScene:
    a = np.radians(angle_deg)
    centre = (np.array([SHAPE[1], SHAPE[0]]) / 2 + offset_px) * UM
    s = np.linspace(-length_um / 2, length_um / 2, int(length_um / 4) + 1)
    return fiber_scene(centre + s[:, None] * np.array([np.cos(a), np.sin(a)]), width_um)


def the_fiber(scene: FiberScene, params: VisionParams | None = None, seed: int = 0):
    image, (truth,) = render_top_view(scene, um_per_px=UM, image_shape=SHAPE, seed=seed)
    fibers = [o for o in analyze_image(image, um_per_px=UM, params=params).objects if o.object_class == "fiber"]
    assert len(fibers) == 1
    return fibers[0], truth


ANGLES = (0.0, 10.0, 22.5, 45.0, 67.5, 90.0, 112.5, 135.0, 157.5, 170.0)


def test_length_and_width_at_every_orientation():
    """Median absolute length error <= 1 % and the mean within +-0.5 %, width
    median error <= 5 %; the count of steps is 2-8 % long off the axes."""
    length_err, width_err = [], []
    for k, angle in enumerate(ANGLES):
        obj, truth = the_fiber(straight(angle, 680.0, (16.0, 30.0, 44.0)[k % 3]), seed=k)
        length_err.append(obj.length_px / truth.tip_to_tip_px - 1)
        width_err.append(obj.width_um / UM / truth.drawn_width_px - 1)
        assert abs(length_err[-1]) <= 0.01, (angle, length_err[-1])
        assert obj.length_um == pytest.approx(obj.length_px * UM)
    assert np.median(np.abs(length_err)) <= 0.01 and abs(np.mean(length_err)) <= 0.005
    assert np.median(np.abs(width_err)) <= 0.05 and max(np.abs(width_err)) <= 0.08


def test_the_count_of_steps_is_kept_beside_the_measured_length():
    obj, truth = the_fiber(straight(22.5, 680.0, 20.0))
    assert obj.length_steps_um / UM > truth.length_px * 1.03  # sqrt 2 steps at 22.5°: the old over-estimate
    assert obj.length_um / UM == pytest.approx(truth.tip_to_tip_px, rel=0.01)
    entry = analyze_image(render_top_view(straight(22.5, 680.0, 20.0), um_per_px=UM, image_shape=SHAPE)[0],
                          um_per_px=UM).to_dict()["objects"][0]
    assert entry["length_steps_um"] == pytest.approx(obj.length_steps_um, abs=1e-3)
    (u0, v0), (u1, v1) = entry["tips_px"]
    assert np.hypot(u1 - u0, v1 - v0) == pytest.approx(truth.tip_to_tip_px, rel=0.01)  # a straight fiber


def test_steps_method_gives_the_count():
    steps = VisionParams(measure=MeasureParams(method="steps"))
    obj, _truth = the_fiber(straight(45.0, 680.0, 20.0), params=steps)
    assert obj.length_um == pytest.approx(obj.length_steps_um) and obj.centerline_px is None


def test_curved_fiber_length():
    """A half circle of radius 110 px: the arc plus the two rounded ends."""
    t = np.linspace(0.0, np.pi, 200)
    r = 110.0 * UM
    pts = np.column_stack([210 * UM + r * np.cos(t), 290 * UM - r * np.sin(t)])
    obj, truth = the_fiber(fiber_scene(pts, 24.0))
    assert obj.length_px == pytest.approx(truth.tip_to_tip_px, rel=0.01)
    assert obj.width_um / UM == pytest.approx(truth.drawn_width_px, rel=0.05)
    # the rounded ends continue the arc downwards: the tips stay a diameter apart
    assert obj.curl == pytest.approx(truth.tip_to_tip_px / (2 * 110.0), rel=0.02)


def test_a_neighbour_beside_the_fiber_does_not_widen_it():
    """A second fiber 8 px from the first's edge falls inside the cross-sections:
    the edge search stops at the first fall below the edge level."""
    a = straight(0.0, 680.0, 20.0, offset_px=(0.3, -12.0)).fibers[0]
    b = straight(0.0, 680.0, 20.0, offset_px=(0.3, 6.0 + 20.0 / UM)).fibers[0]
    image, truths = render_top_view(FiberScene((a, b), field_um=(SHAPE[1] * UM, SHAPE[0] * UM)), um_per_px=UM,
                                    image_shape=SHAPE)
    fibers = [o for o in analyze_image(image, um_per_px=UM).objects if o.object_class == "fiber"]
    assert len(fibers) == 2
    for o in fibers:
        assert o.width_um / UM == pytest.approx(truths[0].drawn_width_px, rel=0.05)
        assert o.length_px == pytest.approx(truths[0].tip_to_tip_px, rel=0.01)


def test_sixteen_bit_frames_measure_the_same():
    image, (truth,) = render_top_view(straight(30.0, 680.0, 24.0), um_per_px=UM, image_shape=SHAPE)
    eight = [o for o in analyze_image(image, um_per_px=UM).objects if o.object_class == "fiber"]
    sixteen = [o for o in analyze_image(image.astype(np.uint16) * 257, um_per_px=UM).objects
               if o.object_class == "fiber"]
    assert len(eight) == len(sixteen) == 1
    assert sixteen[0].length_um == pytest.approx(eight[0].length_um, rel=1e-3)
    assert sixteen[0].width_um == pytest.approx(eight[0].width_um, rel=1e-2)
    assert sixteen[0].centerline_px is not None


def test_a_fiber_cut_by_the_frame_edge_is_measured_without_error():
    obj, _truth = the_fiber(straight(0.0, 1100.0, 20.0, offset_px=(-70.0, 0.0)))
    assert obj.touches_border and obj.centerline_px is not None
    assert obj.centerline_px[:, 0].min() >= -1.0  # the tip found at the frame's edge, not beyond it


def test_a_particle_stuck_to_the_fiber_is_left_out_of_its_centerline_and_width():
    """A debris particle touching the fiber's side joins its mask; the
    cross-sections through it are wider than a fiber and are not followed."""
    from fibrobot_core.sim.scene import DebrisModel

    fiber = straight(0.0, 680.0, 20.0).fibers[0]
    centre = fiber.centerline_um[len(fiber.centerline_um) // 2]
    blob = DebrisModel(centre_um=(float(centre[0]), float(centre[1]) + 18.0, 10.0), axes_um=(40.0, 26.0),
                       heading_deg=0.0, brightness=120.0)
    scene = FiberScene(fibers=(fiber,), field_um=(SHAPE[1] * UM, SHAPE[0] * UM), debris=(blob,))
    obj, truth = the_fiber(scene)
    assert obj.length_px == pytest.approx(truth.tip_to_tip_px, rel=0.01)
    assert obj.width_um / UM == pytest.approx(truth.drawn_width_px, rel=0.05)
    assert np.ptp(obj.centerline_px[:, 1]) < 1.5  # nearly straight past the particle (followed: 3.9 px)
