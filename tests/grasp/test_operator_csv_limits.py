"""The operator's CSV from elsewhere: a size cap before it is read, and matching its rows to the
detected objects in time that grows with rows + objects, not rows x objects."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.cli import main
from fibrobot_core.errors import BadInputError
from fibrobot_core.grasp.evaluation import compare_with_operator, pair_distance_px, read_operator_csv
from fibrobot_core.vision.frames import read_image
from tests.conftest import SAMPLE_IMAGE

UM = 4.49


@pytest.fixture(scope="module")
def sample():
    return analyze_image(read_image(SAMPLE_IMAGE), um_per_px=UM)


class Watched:
    """An object of the analysis whose mask counts how often it is read."""

    def __init__(self, obj, reads: list):
        self._obj, self._reads = obj, reads

    @property
    def mask(self):
        self._reads.append(self._obj.id)
        return self._obj.mask

    def __getattr__(self, name):
        return getattr(self._obj, name)


def _reference(objects, choices, *, um_per_px, tolerance_um):
    """The matching as specified (grasp/evaluation.py's docstring), object by object, row by row."""
    tol = tolerance_um / um_per_px

    def dist(o, p):
        u0, v0, _, _ = o.bbox_px
        r, c = np.nonzero(o.mask)
        return float(np.hypot(c + u0 - p[0], r + v0 - p[1]).min()) if r.size else float("inf")

    chosen, tp, fn, fp, tn, distances = {}, 0, 0, 0, 0, []
    for pts in choices:
        near = [(max(dist(o, pts[0]), dist(o, pts[1])), o.id) for o in objects]
        near = [d for d in near if d[0] <= tol]
        if not near:
            fn += 1
            continue
        k = min(near)[1]
        if k in chosen:
            continue  # one case per object
        chosen[k] = pts
    for o in objects:
        g = o.wet_grasp
        algo = g is not None and g.graspable
        op = chosen.get(o.id)
        if op is not None and algo:
            tp += 1
            distances.append(pair_distance_px(op, g.grasp_points_px) * um_per_px)
        elif op is not None:
            fn += 1
        elif algo:
            fp += 1
        else:
            tn += 1
    return tp, fn, fp, tn, distances


def _choices_near_objects(sample, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        o = sample.objects[k % len(sample.objects)]
        a, b = o.path_px[0] if len(o.path_px) else o.bbox_px[:2], o.bbox_px[2:]
        pts = np.array([a, b], dtype=float) + rng.normal(0, 15, (2, 2))
        out.append(pts)
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_matching_is_the_specified_one(sample, seed):
    choices = _choices_near_objects(sample, 120, seed)
    got = compare_with_operator(sample.objects, choices, um_per_px=UM, tolerance_um=150.0)
    tp, fn, fp, tn, distances = _reference(sample.objects, choices, um_per_px=UM, tolerance_um=150.0)
    assert (got.tp, got.fn, got.fp, got.tn) == (tp, fn, fp, tn)
    assert got.distances_um == pytest.approx(distances)


def test_each_object_is_looked_at_once_however_many_rows(sample):
    reads: list = []
    objects = [Watched(o, reads) for o in sample.objects]
    choices = _choices_near_objects(sample, 200_000, 3)
    result = compare_with_operator(objects, choices, um_per_px=UM, tolerance_um=150.0)
    assert result.tp + result.fn + result.fp + result.tn > 0
    assert len(reads) <= 2 * len(objects)  # was 2 x rows x objects: 200,000 rows took minutes


def test_a_200000_row_csv_is_read_and_evaluated(tmp_path, sample, capsys):
    rows = _choices_near_objects(sample, 200_000, 4)
    path = tmp_path / "operator.csv"
    path.write_text("image,u1,v1,u2,v2\n" + "".join(
        f"sample_fibers.png,{p[0, 0]:.2f},{p[0, 1]:.2f},{p[1, 0]:.2f},{p[1, 1]:.2f}\n" for p in rows))
    assert len(read_operator_csv(path)["sample_fibers.png"]) == 200_000
    assert main(["evaluate", str(SAMPLE_IMAGE), "--truth", str(path), "--um-per-px", str(UM)]) == 0
    assert "operator choices on them 200000" in capsys.readouterr().out


def test_a_csv_over_the_size_limit_is_refused_unread(tmp_path):
    path = tmp_path / "big.csv"
    path.write_text("image,u1,v1,u2,v2\n" + "a.png,1,2,3,4\n" * 1000)
    with pytest.raises(BadInputError, match=r"big.csv is 14 kB; the limit is 1 kB") as err:
        read_operator_csv(path, max_bytes=1000)
    assert "\n" not in str(err.value)
    assert len(read_operator_csv(path, max_bytes=100_000)["a.png"]) == 1000


@pytest.mark.parametrize("text, message", [
    (b"\xff\xfe\x00junk", "not UTF-8"),
    (b"image,u1,v1\n", "header"),
    (b"image,u1,v1,u2,v2\na.png,1,2,3\n", "line 2: expected 5 columns"),
    (b"image,u1,v1,u2,v2\na.png,1,2,3,x\n", "must be numbers"),
    (b"image,u1,v1,u2,v2\na.png,1,2,3,nan\n", "finite"),
])
def test_bad_csv_files_are_one_clear_line(tmp_path, text, message):
    path = tmp_path / "op.csv"
    path.write_bytes(text)
    with pytest.raises(BadInputError, match=message) as err:
        read_operator_csv(path)
    assert "\n" not in str(err.value)
