"""Wet-fiber inspection (SPEC 4): the rules, their explanations, edge cases."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.grasp.params import WetGraspParams
from tests.vision.drawing import frame, stroke, to_uint8

UM = 4.0  # µm per pixel: a 1000 µm fiber is 250 px
RULE_ORDER = ["class", "border", "length", "ending_e1", "ending_e2", "middle_length", "straightness", "fold",
              "clearance", "borderline"]  # borderline: a chosen pair is not within the noise of a threshold


def analyse(img, **grasp):
    params = VisionParams(grasp_wet=WetGraspParams(**grasp)) if grasp else None
    return analyze_image(to_uint8(img), um_per_px=UM, params=params)


def fibers(result):
    return [o for o in result.objects if o.object_class == "fiber"]


def rules_of(obj):
    return {r["name"]: r for r in obj.to_dict()["rules"]}


def test_straight_long_fiber_is_graspable_at_e_min_from_each_end():
    img = stroke(frame((200, 400)), [(40, 100), (360, 100)], 8, 150)  # 320 px = 1280 µm
    (obj,) = fibers(analyse(img))
    d = obj.to_dict()
    assert d["graspable"] and d["failed_rule"] is None
    assert [r["name"] for r in d["rules"]] == RULE_ORDER and all(r["passed"] for r in d["rules"])
    # longest L' first: both endings at e_min (200 µm)
    assert d["e1_um"] == pytest.approx(200) and d["e2_um"] == pytest.approx(200)
    # endings are measured from the fiber's tips (a round cap of 4 px beyond
    # each drawn end point), not from the skeleton's ends, which stop short
    assert d["l_prime_um"] == pytest.approx((320 + 8) * UM - 400, abs=15)
    (u1, v1), (u2, v2) = d["grasp_points_px"]
    assert v1 == pytest.approx(100, abs=1.5) and v2 == pytest.approx(100, abs=1.5)
    assert sorted([u1, u2]) == pytest.approx([40 + 50, 360 - 50], abs=4)
    assert d["grasp_points_um"] == pytest.approx(np.array(d["grasp_points_px"]) * UM)
    units = {r["name"]: r["unit"] for r in d["rules"]}
    assert units["straightness"] == "deg" and units["middle_length"] == "µm" and units["clearance"] == "µm"


def test_northern_grasp_point_comes_first():
    img = stroke(frame((420, 200)), [(100, 380), (100, 40)], 8, 150)  # drawn from south to north
    (obj,) = fibers(analyse(img))
    (_, v1), (_, v2) = obj.wet_grasp.grasp_points_px
    assert v1 < v2


def test_fiber_shorter_than_two_endings_and_middle_fails_length():
    img = stroke(frame((200, 400)), [(100, 100), (250, 100)], 8, 150)  # 600 µm < 200 + 200 + 400
    (obj,) = fibers(analyse(img))
    d = obj.to_dict()
    assert not d["graspable"] and d["failed_rule"] == "length"
    assert d["grasp_points_px"] is None and d["grasp_points_um"] is None
    assert rules_of(obj)["length"]["value"] == pytest.approx((150 + 8) * UM, rel=0.03)  # tip to tip


def test_longer_middle_needed_makes_the_fiber_too_short():
    img = stroke(frame((200, 400)), [(60, 100), (300, 100)], 8, 150)  # 960 µm
    (obj,) = fibers(analyse(img))
    assert obj.wet_grasp.graspable
    (obj,) = fibers(analyse(img, l_min_um=700.0))  # needs 200 + 700 + 200 µm
    assert obj.wet_grasp.failed_rule == "length"
    assert rules_of(obj)["length"]["value"] < 1100


def test_curly_fiber_fails_straightness_with_the_measured_angle():
    t = np.linspace(0, 1.5 * np.pi, 150)
    pts = np.column_stack([200 + 140 * np.cos(t), 200 + 140 * np.sin(t)])  # a 3/4 circle, r = 560 µm
    (obj,) = fibers(analyse(stroke(frame((400, 400)), pts, 8, 150)))
    d = obj.to_dict()
    assert d["failed_rule"] == "straightness"
    straight = rules_of(obj)["straightness"]
    assert not straight["passed"] and straight["value"] < 150 and straight["unit"] == "deg"
    assert rules_of(obj)["middle_length"]["passed"]


def test_fiber_whose_only_straight_sections_are_too_short():
    # a U: straight legs of 150 µm (shorter than a grasping section) joined by
    # a half circle of radius 250 µm; every pair of grasp points sees the bend
    r = 62.5
    t = np.linspace(np.pi, 0, 60)
    arc = np.column_stack([200 + r * np.cos(t), 80 + r * np.sin(t)])
    pts = np.vstack([[arc[0] - [0, 37.5]], arc, [arc[-1] - [0, 37.5]]])
    (obj,) = fibers(analyse(stroke(frame((220, 400)), pts, 6, 150)))
    assert obj.wet_grasp.failed_rule == "straightness"
    assert rules_of(obj)["straightness"]["value"] < 150


def test_hooked_ending_fails_fold():
    # the last 350 µm fold back beside the fiber: the ending at E points back
    # past the grasp line instead of away from it
    pts = [(40, 100), (330, 100), (350, 130), (300, 150)]
    (obj,) = fibers(analyse(stroke(frame((220, 400)), pts, 6, 150),
                            theta_min_deg=120.0, e_min_um=100.0, e_max_um=400.0))
    assert obj.wet_grasp.failed_rule == "fold"
    fold = rules_of(obj)["fold"]
    assert fold["value"] <= 90 and fold["unit"] == "deg"
    assert rules_of(obj)["straightness"]["passed"]


def test_neighbour_within_jaw_clearance_rejects_the_grasp():
    img = frame((260, 420))
    stroke(img, [(40, 100), (380, 100)], 8, 150)
    stroke(img, [(20, 125), (200, 125)], 8, 150)  # runs 25 px = 100 µm beside the west half
    res = analyse(img)
    main = max(fibers(res), key=lambda o: o.length_um)
    d = main.to_dict()
    assert not d["graspable"] and d["failed_rule"] == "clearance"
    assert rules_of(main)["clearance"]["value"] < 150
    # with a smaller jaw clearance the same fiber is graspable
    main2 = max(fibers(analyse(img, jaw_clearance_um=60.0)), key=lambda o: o.length_um)
    assert main2.wet_grasp.graspable


def test_grasp_moves_inward_to_avoid_a_neighbour_near_an_end():
    img = frame((260, 420))
    stroke(img, [(40, 100), (380, 100)], 8, 150)
    stroke(img, [(60, 118), (130, 250)], 8, 150)  # close to the west end only
    main = max(fibers(analyse(img)), key=lambda o: o.length_um)
    d = main.to_dict()
    assert d["graspable"] and d["e1_um"] + d["e2_um"] > 400  # one ending grew past e_min


def test_fiber_touching_the_border_is_not_graspable():
    img = stroke(frame((200, 400)), [(-5, 100), (330, 100)], 8, 150)
    (obj,) = fibers(analyse(img))
    assert obj.wet_grasp.failed_rule == "border"


def test_loop_and_bond_fail_class():
    img = frame((400, 700))
    t = np.linspace(0, 2 * np.pi, 120)
    stroke(img, np.column_stack([150 + 90 * np.cos(t), 200 + 90 * np.sin(t)]), 7, 150)
    stroke(img, [(380, 60), (660, 340)], 8, 150)
    stroke(img, [(380, 340), (660, 60)], 8, 150)
    res = analyse(img)
    assert sorted(o.object_class for o in res.objects) == ["bond", "other"]
    for o in res.objects:
        d = o.to_dict()
        assert d["failed_rule"] == "class" and d["rules"] == [
            {"name": "class", "passed": False, "value": o.object_class, "unit": ""}]


def test_two_fibers_touching_at_one_pixel_are_not_graspable():
    img = frame((300, 420))
    stroke(img, [(40, 100), (380, 100)], 8, 150)
    stroke(img, [(200, 106), (300, 280)], 8, 150)  # its end touches the first fiber's edge
    res = analyse(img)
    assert len(res.objects) == 1 and res.objects[0].object_class == "other"
    assert res.objects[0].wet_grasp.failed_rule == "class"


def test_tiny_fragments_and_empty_frames():
    img = frame((200, 400))
    stroke(img, [(100, 100), (115, 100)], 6, 150)  # debris
    assert analyse(img).objects == []
    assert analyse(frame((200, 400))).objects == []


def test_dry_and_bond_modes_give_the_2d_analysis_without_wet_keys():
    img = stroke(frame((200, 400)), [(40, 100), (360, 100)], 8, 150)
    for mode in ("dry-fiber", "bond"):
        res = analyze_image(to_uint8(img), um_per_px=UM, mode=mode)
        d = res.objects[0].to_dict()
        assert "graspable" not in d and res.to_dict()["mode"] == mode
    with pytest.raises(ValueError, match="mode must be one of"):
        analyze_image(to_uint8(img), um_per_px=UM, mode="dry")


def test_grasp_parameters_are_validated():
    from fibrobot_core.errors import ParameterError
    from fibrobot_core.params import params_from_mapping

    with pytest.raises(ParameterError, match="e_min_um .* must not exceed grasp_wet.e_max_um"):
        params_from_mapping(VisionParams, {"grasp_wet": {"e_min_um": 700.0}})
    with pytest.raises(ParameterError, match="theta_min_deg = 200 is out of range"):
        params_from_mapping(VisionParams, {"grasp_wet": {"theta_min_deg": 200}})


def test_debris_near_a_grasp_point_blocks_it():
    img = frame((200, 400))
    stroke(img, [(40, 100), (360, 100)], 8, 150)
    stroke(img, [(80, 125), (110, 125)], 6, 150)  # a 30 px particle: debris, not an object
    res = analyse(img)
    assert len(res.objects) == 1
    d = res.objects[0].to_dict()
    # the west grasp point moves inward, clear of the particle (it would sit at u = 90 otherwise)
    assert d["graspable"] and d["e1_um"] > 200
    assert rules_of(res.objects[0])["clearance"]["value"] >= 150


def test_ending_rules_follow_the_reported_point_order():
    img = stroke(frame((300, 450)), [(40, 100), (60, 140), (400, 120)], 8, 150)
    (obj,) = fibers(analyse(img))
    d = obj.to_dict()
    assert d["graspable"]
    assert rules_of(obj)["ending_e1"]["value"] == pytest.approx(d["e1_um"])
    assert rules_of(obj)["ending_e2"]["value"] == pytest.approx(d["e2_um"])


def test_length_runs_edge_to_edge():
    img = np.full((40, 900), 10.0)
    img[18:23, 50:850] = 150  # 800 px = 800 µm from edge to edge, sharp edges
    res = analyze_image(to_uint8(img), um_per_px=1.0,
                        params=VisionParams(grasp_wet=WetGraspParams(smoothing_um=0.0, e_min_um=200.0,
                                                                     l_min_um=400.0, jaw_clearance_um=10.0)))
    (obj,) = fibers(res)
    assert rules_of(obj)["length"]["value"] == pytest.approx(800, abs=1.5)


def test_extreme_candidate_parameters_still_decide():
    # 0.5 µm steps over endings up to 8 mm would be 10^8 pairs; the search caps
    # the candidates a side and still finds the longest middle section
    img = stroke(frame((200, 1000)), [(20, 100), (980, 100)], 8, 150)
    (obj,) = fibers(analyse(img, candidate_step_um=0.5, e_max_um=8000.0, l_min_um=0.0))
    d = obj.to_dict()
    assert d["graspable"] and d["e1_um"] == pytest.approx(200) and d["e2_um"] == pytest.approx(200)
