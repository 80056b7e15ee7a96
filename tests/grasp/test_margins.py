"""Stable wet decisions: the pair with the largest margin to the rules'
thresholds, and borderline fibers (issue 15, Deliver 5)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fibrobot_core.grasp.margins import Margins, margin
from fibrobot_core.grasp.params import WetGraspParams
from fibrobot_core.grasp.wet import decide_on_path

P = WetGraspParams()
FREE = 1000.0  # clearance everywhere (µm)


def arc(length_um: float, radius_um: float, step_um: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A circular arc as a centerline (µm) and its arc length."""
    s = np.arange(0.0, length_um + 1e-9, step_um)
    t = s / radius_um
    return np.column_stack([radius_um * np.sin(t), radius_um * (1 - np.cos(t))]), s


def straight(length_um: float) -> tuple[np.ndarray, np.ndarray]:
    s = np.arange(0.0, length_um + 1e-9, 1.0)
    return np.column_stack([s, np.zeros_like(s)]), s


def test_a_pair_at_the_threshold_is_passed_over_for_a_safe_one():
    # on an arc, straightness improves as the grasp points move in; at e_min
    # the pair passes by a hair (deficit (L' + e_min/2) / 2R = 29.99 deg)
    radius = (1600 - 2 * 200 + 100) / 2 / np.radians(29.99)
    pts, s = arc(1600.0, radius)
    d = decide_on_path(pts, s, P, lambda _p: FREE)
    assert d.graspable and not d.borderline
    straightness = next(r.value for r in d.rules if r.name == "straightness")
    # safe_margin noises clear of theta_min, and no further in than that needs (a candidate step)
    assert straightness >= P.theta_min_deg + P.safe_margin * P.noise_straightness_deg - 1e-6
    deficit_allowed = np.radians(180 - P.theta_min_deg - P.safe_margin * P.noise_straightness_deg)
    longest = 2 * radius * deficit_allowed - 100
    assert longest - 2 * P.candidate_step_um - 1 <= d.l_prime_um <= longest + 1e-6


def test_a_straight_fiber_keeps_the_longest_middle_section():
    pts, s = straight(2000.0)
    d = decide_on_path(pts, s, P, lambda _p: FREE)
    assert d.graspable and not d.borderline
    assert d.e1_um == pytest.approx(P.e_min_um) and d.e2_um == pytest.approx(P.e_min_um)
    # the nearest rule: 30 deg of straightness to spare, which is still far (60 noises)
    assert d.borderline_rule == "straightness"
    assert d.margin == pytest.approx((180.0 - P.theta_min_deg) / P.noise_straightness_deg)


def test_a_fiber_long_enough_by_less_than_its_noise_is_borderline():
    needed = 2 * P.e_min_um + P.l_min_um
    pts, s = straight(needed + 0.5 * P.noise_length_um)
    d = decide_on_path(pts, s, P, lambda _p: FREE)
    assert d.borderline and d.borderline_rule in ("length", "middle_length")
    assert not d.graspable and d.failed_rule == "borderline"
    assert d.margin < 1.0
    assert d.grasp_points_px is not None  # the pair it would take, for the operator to see
    out = d.to_dict(1.0)
    assert out["borderline"] is True and out["borderline_rule"] == d.borderline_rule
    assert out["rules"][-1]["name"] == "borderline" and out["rules"][-1]["passed"] is False


def test_allow_borderline_makes_it_graspable_and_still_says_so():
    needed = 2 * P.e_min_um + P.l_min_um
    pts, s = straight(needed + 0.5 * P.noise_length_um)
    d = decide_on_path(pts, s, dataclasses.replace(P, allow_borderline=True), lambda _p: FREE)
    assert d.graspable and d.borderline and d.failed_rule is None


def test_a_fiber_whose_best_pair_is_barely_straight_enough_is_borderline():
    # the straightest pair (shortest L' = l_min) has a deficit of 29.9 deg: 0.1 deg to spare
    radius = (P.l_min_um + 100) / 2 / np.radians(29.9)
    pts, s = arc(2 * P.e_min_um + P.l_min_um + 60, radius)
    d = decide_on_path(pts, s, P, lambda _p: FREE)
    assert d.borderline and d.borderline_rule in ("straightness", "middle_length")
    assert not d.graspable


def test_clearance_near_its_threshold_moves_the_choice_or_marks_it():
    pts, s = straight(2000.0)
    # an obstacle near the fiber's first 400 µm: 152 µm free there (2 µm over the jaw clearance)
    d = decide_on_path(pts, s, P, lambda p: 152.0 if p[0] < 400 else FREE)
    assert d.graspable and not d.borderline
    assert min(d.grasp_points_px[:, 0]) >= 400  # the grasp point moved past the obstacle
    # everywhere within one noise: borderline on clearance
    d = decide_on_path(pts, s, P, lambda _p: P.jaw_clearance_um + 0.5 * P.noise_clearance_um)
    assert d.borderline and d.borderline_rule == "clearance" and not d.graspable


def test_rejected_fibers_are_not_borderline():
    pts, s = straight(100.0)
    d = decide_on_path(pts, s, P, lambda _p: FREE)
    assert not d.graspable and d.failed_rule == "length"
    assert d.to_dict(1.0)["borderline"] is False and d.to_dict(1.0)["borderline_rule"] is None


def test_margins_are_slack_over_noise():
    assert margin("straightness", 151.0, P) == pytest.approx(1.0 / P.noise_straightness_deg)
    m = Margins.of({"length": 900.0, "straightness": 150.1, "fold": 170.0}, P)
    assert m.nearest_rule == "straightness" and m.borderline


def test_the_overlay_png_draws_a_borderline_fiber_in_its_own_colour():
    from fibrobot_core.analysis import analyze_image
    from fibrobot_core.analysis.overlay import BORDERLINE_COLOUR, render_overlay
    from tests.vision.drawing import frame, stroke

    img = stroke(frame((200, 400)), [(40, 100), (360, 100)], 8, 150)
    result = analyze_image(img, um_per_px=4.0)
    (fiber,) = [o for o in result.objects if o.object_class == "fiber"]
    before = render_overlay(img, result)
    assert not (before == BORDERLINE_COLOUR).all(axis=2).any()
    needed = 2 * P.e_min_um + P.l_min_um
    fiber.wet_grasp = decide_on_path(*straight(needed + 0.5 * P.noise_length_um), P, lambda _p: FREE)
    after = render_overlay(img, result)
    assert (after == BORDERLINE_COLOUR).all(axis=2).sum() > 100  # its skeleton and outline
