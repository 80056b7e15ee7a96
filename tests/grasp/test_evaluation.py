"""fibrobot evaluate: agreement with an operator's choices (CSV)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.cli import main
from fibrobot_core.errors import BadInputError
from fibrobot_core.grasp.evaluation import read_operator_csv
from fibrobot_core.vision.frames import read_image
from tests.conftest import SAMPLE_IMAGE

UM = 4.49


@pytest.fixture(scope="module")
def sample():
    return analyze_image(read_image(SAMPLE_IMAGE), um_per_px=UM)


def write_csv(path, rows):
    path.write_text("image,u1,v1,u2,v2\n" + "".join(f"{r[0]},{r[1]},{r[2]},{r[3]},{r[4]}\n" for r in rows))
    return path


def test_operator_who_agrees_exactly(tmp_path, sample, capsys):
    rows = [("sample_fibers.png", *o.wet_grasp.grasp_points_px.ravel()) for o in sample.objects
            if o.wet_grasp.graspable]
    truth = write_csv(tmp_path / "op.csv", rows)
    out = tmp_path / "e.json"
    assert main(["evaluate", str(SAMPLE_IMAGE), "--truth", str(truth), "--um-per-px", str(UM),
                 "--json", str(out)]) == 0
    total = json.loads(out.read_text())["total"]
    n_graspable = len(rows)
    assert total["tp"] == n_graspable and total["fn"] == 0 and total["fp"] == 0
    # true negatives: every object nobody chose, tangles and bonds included
    assert total["tn"] == sum(not o.wet_grasp.graspable for o in sample.objects)
    assert total["sensitivity"] == 1.0 and total["specificity"] == 1.0
    assert total["mean_grasp_point_distance_um"] == pytest.approx(0.0, abs=1e-6)
    assert "sensitivity 1.000  specificity 1.000" in capsys.readouterr().out


def test_operator_who_differs(tmp_path, sample):
    graspable = [o for o in sample.objects if o.wet_grasp.graspable]
    rejected_fiber = next(o for o in sample.objects if o.object_class == "fiber" and not o.wet_grasp.graspable)
    rows = []
    # agrees on the first two, with grasp points shifted 20 px (90 µm) along u
    for o in graspable[:2]:
        (u1, v1), (u2, v2) = o.wet_grasp.grasp_points_px
        rows.append(("sample_fibers.png", u1 + 20, v1, u2 + 20, v2))
    # would grasp a fiber the algorithm rejected
    mid = rejected_fiber.path_px[len(rejected_fiber.path_px) // 2]
    rows.append(("sample_fibers.png", mid[0] - 30, mid[1], mid[0] + 30, mid[1]))
    # and points at a fiber nowhere in the image
    rows.append(("sample_fibers.png", 5, 5, 8, 8))
    truth = write_csv(tmp_path / "op.csv", rows)
    out = tmp_path / "e.json"
    assert main(["evaluate", str(SAMPLE_IMAGE), "--truth", str(truth), "--um-per-px", str(UM),
                 "--json", str(out)]) == 0
    total = json.loads(out.read_text())["total"]
    assert total["tp"] == 2
    assert total["fn"] == 2  # the rejected fiber, and the undetected one
    assert total["fp"] == len(graspable) - 2
    assert total["sensitivity"] == pytest.approx(0.5)
    assert total["mean_grasp_point_distance_um"] == pytest.approx(20 * UM, rel=0.01)


@pytest.mark.parametrize("text, message", [
    ("img,u1\n", "first line must be the header"),
    ("image,u1,v1,u2,v2\na.png,1,2,3\n", "line 2: expected 5 columns"),
    ("image,u1,v1,u2,v2\na.png,1,2,x,4\n", "line 2: u1,v1,u2,v2 must be numbers"),
    ("image,u1,v1,u2,v2\na.png,1,2,nan,4\n", "finite"),
])
def test_malformed_operator_csv(tmp_path, text, message):
    path = tmp_path / "op.csv"
    path.write_text(text)
    with pytest.raises(BadInputError, match=message):
        read_operator_csv(path)


def test_malformed_csv_exits_2(tmp_path, capsys):
    path = tmp_path / "op.csv"
    path.write_text("nonsense\n")
    assert main(["evaluate", str(SAMPLE_IMAGE), "--truth", str(path), "--um-per-px", str(UM)]) == 2
    assert "header" in capsys.readouterr().err


def test_a_second_choice_on_the_same_fiber_is_no_second_case(sample):
    from fibrobot_core.grasp.evaluation import compare_with_operator

    fiber = next(o for o in sample.objects if o.wet_grasp.graspable)
    pts = fiber.wet_grasp.grasp_points_px
    agreement = compare_with_operator(sample.objects, [pts, pts], um_per_px=UM)
    assert agreement.tp == 1 and agreement.fn == 0 and agreement.repeated_rows == 1


def test_every_object_the_operator_did_not_list_is_a_negative_tangles_included(sample):
    from fibrobot_core.grasp.evaluation import compare_with_operator

    agreement = compare_with_operator(sample.objects, [], um_per_px=UM)
    n_graspable = sum(o.wet_grasp.graspable for o in sample.objects)
    assert any(o.object_class != "fiber" for o in sample.objects)  # the sample has tangles or bonds
    assert agreement.fp == n_graspable
    assert agreement.tn == len(sample.objects) - n_graspable  # every other object, whatever its class


def test_a_choice_is_matched_by_the_object_not_by_where_on_it(sample):
    from fibrobot_core.grasp.evaluation import compare_with_operator

    fiber = max((o for o in sample.objects if o.wet_grasp.graspable), key=lambda o: o.length_um)
    path = fiber.path_px.astype(float)
    # the operator grasps the same fiber much further in: points on the fiber, far from the algorithm's
    inner = np.array([path[len(path) // 3], path[2 * len(path) // 3]])
    agreement = compare_with_operator(sample.objects, [inner], um_per_px=UM)
    assert agreement.tp == 1 and agreement.fn == 0
    # the grasp points' distance is reported apart: both pairs on the fiber both chose
    expected = min(np.hypot(*(inner - fiber.wet_grasp.grasp_points_px).T).mean(),
                   np.hypot(*(inner - fiber.wet_grasp.grasp_points_px[::-1]).T).mean()) * UM
    assert expected > 150.0  # beyond the old midpoint tolerance
    assert agreement.distances_um == [pytest.approx(expected)]


def test_a_fiber_the_operator_chose_and_the_algorithm_did_not_is_a_false_negative(sample):
    from fibrobot_core.grasp.evaluation import compare_with_operator

    tangle = next(o for o in sample.objects if o.object_class != "fiber")
    on_it = tangle.path_px if len(tangle.path_px) else np.argwhere(tangle.skeleton)[:, ::-1] + tangle.bbox_px[:2]
    pts = np.array([on_it[0], on_it[-1]], dtype=float)
    agreement = compare_with_operator(sample.objects, [pts], um_per_px=UM)
    assert agreement.fn == 1 and agreement.distances_um == []
