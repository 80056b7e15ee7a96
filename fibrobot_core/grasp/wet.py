"""Wet-fiber inspection and grasp-point pairs in 2D (SPEC 4).

A fiber is grasped by two grippers at B and E, one near each end.  Along the
fiber they split it into ending e1 (start to B), middle section L' (B to E)
and ending e2 (E to the end).  Around each grasp point lies a grasping section
of length e_min: A and C are e_min/2 before and after B along the fiber, D and
F the same around E.  A pair is valid when, in this order:

- ``middle_length``: L' >= l_min;
- ``straightness``: at B, angle(BE, BA) >= theta_min and angle(BE, BC) <=
  180 - theta_min (likewise at E with F and D).  The value reported is the
  smallest of angle(BE, BA), 180 - angle(BE, BC) and their E counterparts, so
  it passes when >= theta_min;
- ``fold``: the angle between BE and the line from B to its nearest fiber end
  is > 90 deg (likewise at E): the ending is not folded back;
- ``clearance``: no other object and no image edge within the jaw clearance of
  either grasp point.

The skeleton path is continued to the fiber's tips (thinning stops short of
them) and smoothed; candidates are walked along it from each end,
every ``candidate_step_um``, for endings in [e_min, e_max].  Choice among
valid pairs: the largest margin to the rules' thresholds, counted up to a
safe margin (:mod:`fibrobot_core.grasp.margins`), then the longest L' (the
most fiber between the grippers for the experiment), then the straightest.
A fiber whose chosen pair is within one measurement noise of a threshold is
borderline, and not graspable unless ``allow_borderline``.  Before the pair rules, the object must be
a fiber (class), not cut by the image border (border) and long enough for two
endings and a middle section (length).  A rejected fiber names the first rule
that failed; its values come from the candidate pair that got furthest
through the rules.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from scipy.ndimage import uniform_filter1d

from fibrobot_core.grasp._grasp_kernels import pair_cosines
from fibrobot_core.grasp.margins import Margins, noises
from fibrobot_core.grasp.params import WetGraspParams
from fibrobot_core.grasp.rules import RuleResult, first_failed

MAX_CANDIDATES = 400


@dataclass
class WetGraspDecision:
    graspable: bool
    rules: list[RuleResult]
    grasp_points_px: np.ndarray | None = None  # (2, 2) (u, v); the first is the northern point (gripper N)
    e1_um: float | None = None  # ending at the first grasp point
    e2_um: float | None = None
    l_prime_um: float | None = None
    failed_rule: str | None = field(default=None)
    # a pair passed every rule but one of them is within its measurement noise of the threshold
    borderline: bool = False
    borderline_rule: str | None = None  # the rule nearest its threshold at the chosen pair
    margin: float | None = None  # that rule's margin, in units of its noise

    def to_dict(self, um_per_px: float) -> dict[str, Any]:
        pts = self.grasp_points_px
        return {
            "graspable": self.graspable,
            "grasp_points_px": None if pts is None else np.round(pts, 2).tolist(),
            "grasp_points_um": None if pts is None else np.round(pts * um_per_px, 2).tolist(),
            "e1_um": _r(self.e1_um),
            "e2_um": _r(self.e2_um),
            "l_prime_um": _r(self.l_prime_um),
            "rules": [r.to_dict() for r in self.rules],
            "failed_rule": self.failed_rule,
            "borderline": self.borderline,
            "borderline_rule": self.borderline_rule,
            "margin": _r(self.margin),
        }


def _r(x: float | None) -> float | None:
    return None if x is None else round(float(x), 3)


@dataclass(frozen=True)
class Obstacle:
    """Anything the jaws must keep clear of: ``bbox_px`` = (u0, v0, u1, v1)
    inclusive and ``mask`` inside it (detected objects qualify as they are)."""

    id: int
    bbox_px: tuple[int, int, int, int]
    mask: np.ndarray


class ClearanceProbe:
    """Distance (px) from a point to the nearest pixel of any other obstacle
    (objects and debris particles) or to the image edge, searched within
    ``radius_px``."""

    def __init__(self, obstacles: list[Any], image_shape: tuple[int, int], radius_px: float):
        self.obstacles = obstacles
        self.boxes = np.array([o.bbox_px for o in obstacles], dtype=np.float64).reshape(-1, 4)
        self.box_list = [tuple(o.bbox_px) for o in obstacles]
        self.h, self.w = image_shape
        self.radius = radius_px

    def distance(self, point_uv: np.ndarray, exclude_id: int) -> float:
        u, v = float(point_uv[0]), float(point_uv[1])
        r = self.radius
        best = min(u + 0.5, v + 0.5, self.w - 0.5 - u, self.h - 0.5 - v)  # the frame's edge
        b = self.boxes
        if len(b) > 32:  # many debris particles: filter the boxes in one go
            near = np.flatnonzero((u >= b[:, 0] - r) & (u <= b[:, 2] + r) & (v >= b[:, 1] - r) & (v <= b[:, 3] + r))
        else:
            near = [k for k, (bu0, bv0, bu1, bv1) in enumerate(self.box_list)
                    if bu0 - r <= u <= bu1 + r and bv0 - r <= v <= bv1 + r]
        for k in near:
            obj = self.obstacles[k]
            if obj.id == exclude_id:
                continue
            u0, v0, _u1, _v1 = obj.bbox_px
            c0 = max(0, int(np.floor(u - r)) - u0)
            c1 = min(obj.mask.shape[1], int(np.ceil(u + r)) - u0 + 1)
            r0 = max(0, int(np.floor(v - r)) - v0)
            r1 = min(obj.mask.shape[0], int(np.ceil(v + r)) - v0 + 1)
            if c1 <= c0 or r1 <= r0:
                continue
            rows, cols = np.nonzero(obj.mask[r0:r1, c0:c1])
            if rows.size:
                d = np.hypot(cols + c0 + u0 - u, rows + r0 + v0 - v).min()
                best = min(best, float(d))
        return max(0.0, best)


def extend_to_tips(path_uv: np.ndarray, mask: np.ndarray, origin_uv: tuple[int, int], reach_px: int) -> np.ndarray:
    """Continue both ends of a skeleton path straight on until they leave the
    object's mask.

    Thinning stops short of a fiber's tip (by about half its width, and by a
    pixel more or less depending on the fiber's orientation), but the endings
    e1 and e2 are measured from the fiber's ends.  Each end is continued along
    the direction of its last ``reach_px`` pixels (about a fiber width) in
    half-pixel steps, for at most twice that.
    """
    h, w = mask.shape
    u0, v0 = origin_uv
    steps = np.arange(1, 4 * reach_px + 1) * 0.5

    def tip(end: np.ndarray, before: np.ndarray) -> np.ndarray:
        direction = end - before
        norm = np.hypot(*direction)
        if norm == 0:
            return np.empty((0, 2))
        ray = end + steps[:, None] * (direction / norm)
        c = np.rint(ray[:, 0]).astype(np.int64) - u0
        r = np.rint(ray[:, 1]).astype(np.int64) - v0
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        ok[ok] = mask[r[ok], c[ok]]
        n_in = len(ok) if ok.all() else int(np.argmin(ok))
        # one point a pixel, and the fiber's edge half a pixel beyond the last pixel inside
        last = ray[n_in - 1] if n_in else end
        return np.vstack([ray[:n_in][1::2], last + 0.5 * direction / norm])

    pts = path_uv.astype(np.float64)
    k = min(reach_px, len(pts) - 1)
    if k < 1:
        return pts
    return np.vstack([tip(pts[0], pts[k])[::-1], pts, tip(pts[-1], pts[-1 - k])])


def recentre_on_ridge(path_uv: np.ndarray, mask: np.ndarray, origin_uv: tuple[int, int]) -> np.ndarray:
    """Move each path point across the fiber onto the crest of the mask's
    distance transform, with sub-pixel precision.

    Guo-Hall thinning is not symmetric: the same fiber rotated by 90 degrees
    thins to a skeleton shifted by up to a pixel.  The distance transform (a
    symmetric 5x5 chamfer) is the same in every orientation, so its crest is
    the same centre line, which keeps grasp points and the rules' measurements
    repeatable.
    """
    u0, v0 = origin_uv
    framed = cv2.copyMakeBorder(mask.view(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(framed, cv2.DIST_L2, cv2.DIST_MASK_5)
    pts = path_uv.astype(np.float64)
    n = len(pts)
    if n < 5:
        return pts
    idx = np.arange(n)
    tangent = pts[np.minimum(idx + 2, n - 1)] - pts[np.maximum(idx - 2, 0)]
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    offsets = np.array([-1.0, 0.0, 1.0])
    # samples at -1, 0, +1 px across the fiber (crop coordinates, +1 for the pad)
    su = (pts[:, 0, None] - u0 + 1 + normal[:, 0, None] * offsets).astype(np.float32)
    sv = (pts[:, 1, None] - v0 + 1 + normal[:, 1, None] * offsets).astype(np.float32)
    chunk = 30000  # cv2.remap takes maps of fewer than 32767 rows
    values = np.vstack([cv2.remap(dist, su[i:i + chunk], sv[i:i + chunk], cv2.INTER_LINEAR)
                        for i in range(0, n, chunk)])
    left, mid, right = values[:, 0], values[:, 1], values[:, 2]
    curvature = left - 2 * mid + right
    peaked = curvature < -1e-6
    shift = np.zeros(n)
    shift[peaked] = np.clip(0.5 * (left[peaked] - right[peaked]) / curvature[peaked], -1.0, 1.0)
    return pts + normal * shift[:, None]


def smoothed_path(path_uv: np.ndarray, window_px: int) -> tuple[np.ndarray, np.ndarray]:
    """The path smoothed by a moving average, and its cumulative arc length (px)."""
    pts = path_uv.astype(np.float64)
    if window_px >= 3 and len(pts) > window_px:
        pts = uniform_filter1d(pts, size=window_px, axis=0, mode="nearest")
        pts[0], pts[-1] = path_uv[0], path_uv[-1]  # the ends stay where the fiber ends
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    return pts, s


def inspect_wet_fiber(
    obj: Any,
    *,
    um_per_px: float,
    params: WetGraspParams,
    clearance: ClearanceProbe,
) -> WetGraspDecision:
    """Decide whether ``obj`` (a :class:`~fibrobot_core.analysis.DetectedObject`)
    can be grasped with two grippers, and where."""
    p = params
    rules = [RuleResult("class", obj.object_class == "fiber", obj.object_class, "")]
    if not rules[0].passed:
        return _rejected(rules)
    rules.append(RuleResult("border", not obj.touches_border, bool(obj.touches_border), ""))
    if not rules[-1].passed:
        return _rejected(rules)
    pts, s = wet_centerline(obj, um_per_px, p)
    return decide_on_path(pts, s, p, lambda point: clearance.distance(point, obj.id) * um_per_px, rules)


def wet_centerline(obj: Any, um_per_px: float, p: WetGraspParams) -> tuple[np.ndarray, np.ndarray]:
    """The centerline the wet rules measure on: the skeleton path on the
    ridge, continued to the tips and smoothed, in pixels, and its arc length in µm."""
    window = int(round(p.smoothing_um / um_per_px)) | 1
    origin = (obj.bbox_px[0], obj.bbox_px[1])
    reach = max(2, int(round(obj.width_um / um_per_px)))
    path = extend_to_tips(recentre_on_ridge(obj.path_px, obj.mask, origin), obj.mask, origin, reach)
    pts, s_px = smoothed_path(path, window)
    return pts, s_px * um_per_px


def decide_on_path(pts: np.ndarray, s: np.ndarray, p: WetGraspParams, clearance_at,
                   rules: list[RuleResult] | None = None) -> WetGraspDecision:
    """The length rule, the pair search and the borderline mark on a fiber's
    centerline ``pts`` (N, 2) with arc length ``s`` (µm); ``rules``: those
    already passed (class, border)."""
    rules = list(rules or [])
    length = float(s[-1])
    needed = 2 * p.e_min_um + p.l_min_um
    rules.append(RuleResult("length", length >= needed, length, "µm", needed, noise=p.noise_length_um))
    if not rules[-1].passed:
        return _rejected(rules)

    choice = choose_pair(pts, s, p, clearance_at, by_margin=True)
    if choice.chosen is None:
        return _rejected(rules + choice.rules)
    rules = rules + choice.rules
    margins = Margins.of({r.name: r.value for r in rules}, p)
    border = margins.borderline
    rules.append(RuleResult("borderline", not border or p.allow_borderline, round(margins.smallest, 3), "noise"))
    decision = _chosen(rules, *choice.chosen)
    decision.borderline, decision.borderline_rule, decision.margin = border, margins.nearest_rule, margins.smallest
    if border and not p.allow_borderline:
        decision.graspable, decision.failed_rule = False, "borderline"
    return decision


@dataclass
class PairChoice:
    """The pair rules' results (of the chosen pair, or of the candidate that got
    furthest) and, when chosen, (B, E, e1, e2, L') with B and E in the path's units."""

    rules: list[RuleResult]
    chosen: tuple | None


def choose_pair(pts: np.ndarray, s: np.ndarray, p, clearance_at, *, section_range=None,
                max_section_range_um: float | None = None, by_margin: bool = False) -> PairChoice:
    """The grasp-pair search of SPEC 4 on a planar path: ``pts`` (N, 2) in any
    unit (angles only), ``s`` (N,) its arc length in µm; ``clearance_at(point)``
    the free distance (µm) around a point.  ``section_range(arcs, half)``, if
    given, measures each grasping section (e.g. its height range, for dry
    fibers) and the rule ``flatness`` requires it at most
    ``max_section_range_um``.

    The choice: with ``by_margin`` (``p`` then carries the rules' noises, as
    :class:`WetGraspParams`), the pair with the largest margin up to
    ``p.safe_margin``, then the longest L', then the straightest; without,
    the longest L', then the straightest."""
    length = float(s[-1])
    e_hi = min(p.e_max_um, length - p.e_min_um - p.l_min_um)
    # at most MAX_CANDIDATES endings a side (pairs grow with the square)
    step = max(p.candidate_step_um, (e_hi - p.e_min_um) / (MAX_CANDIDATES - 1))
    endings = np.arange(p.e_min_um, e_hi + 1e-9, step)
    s_b = endings
    s_e = length - endings
    half = p.e_min_um / 2
    b, e, straight_cos, fold_cos = _pair_geometry(pts, s, s_b, s_e, half)

    def degrees(cos: float) -> float:
        return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    l_prime = s_e[None, :] - s_b[:, None]

    ok_middle = l_prime >= p.l_min_um
    cos_theta = np.cos(np.radians(p.theta_min_deg)) + 1e-12
    ok_straight = ok_middle & (straight_cos <= cos_theta)
    ok_fold = ok_straight & (fold_cos < 0.0)
    if section_range is not None:
        range_b, range_e = section_range(s_b, half), section_range(s_e, half)
        flat_range = np.maximum(range_b[:, None], range_e[None, :])
        ok_flat = flat_range <= max_section_range_um
    else:
        flat_range = None
        ok_flat = np.ones_like(ok_fold)
    ok_pair = ok_fold & ok_flat

    nz = noises(p) if by_margin else {}  # only the wet rules' noises are known

    def pair_rules(i: int, j: int, clear_um: float | None) -> list[RuleResult]:
        out = [
            RuleResult("ending_e1", bool(p.e_min_um <= s_b[i] <= p.e_max_um + 1e-9), float(s_b[i]), "µm",
                       p.e_min_um),
            RuleResult("ending_e2", bool(p.e_min_um <= length - s_e[j] <= p.e_max_um + 1e-9),
                       float(length - s_e[j]), "µm", p.e_min_um),
            RuleResult("middle_length", bool(ok_middle[i, j]), float(l_prime[i, j]), "µm", p.l_min_um,
                       noise=nz.get("middle_length")),
            RuleResult("straightness", bool(straight_cos[i, j] <= cos_theta), degrees(straight_cos[i, j]), "deg",
                       p.theta_min_deg, noise=nz.get("straightness")),
            RuleResult("fold", bool(fold_cos[i, j] < 0.0), degrees(fold_cos[i, j]), "deg", 90.0,
                       noise=nz.get("fold")),
        ]
        if flat_range is not None:
            out.append(RuleResult("flatness", bool(ok_flat[i, j]), float(flat_range[i, j]), "µm",
                                  max_section_range_um, at_least=False))
        if clear_um is not None:
            out.append(RuleResult("clearance", clear_um >= p.jaw_clearance_um, clear_um, "µm", p.jaw_clearance_um,
                                  noise=nz.get("clearance")))
        return out

    clear_b: dict[int, float] = {}
    clear_e: dict[int, float] = {}

    def clear_at(i: int, j: int) -> float:
        if i not in clear_b:
            clear_b[i] = clearance_at(b[i])
        if j not in clear_e:
            clear_e[j] = clearance_at(e[j])
        return min(clear_b[i], clear_e[j])

    if ok_pair.any() and by_margin:
        return _choose_by_margin(ok_pair, l_prime, straight_cos, fold_cos, b, e, p, clearance_at, pair_rules,
                                 (s_b, length - s_e))
    if ok_pair.any():
        # longest L' first: L' falls by one step with each step of i + j, so
        # walk the anti-diagonals; within one, the straightest pair first
        best_clear, best_k = -1.0, None
        nb, ne = ok_pair.shape
        for diag in range(nb + ne - 1):
            i_all = np.arange(max(0, diag - ne + 1), min(nb, diag + 1))
            j_all = diag - i_all
            keep = ok_pair[i_all, j_all]
            i_all, j_all = i_all[keep], j_all[keep]
            for k in np.argsort(straight_cos[i_all, j_all], kind="stable"):
                i, j = int(i_all[k]), int(j_all[k])
                clear_um = clear_at(i, j)
                if clear_um >= p.jaw_clearance_um:
                    return PairChoice(pair_rules(i, j, clear_um), (b[i], e[j], s_b[i], length - s_e[j],
                                                                   l_prime[i, j]))
                if clear_um > best_clear:
                    best_clear, best_k = clear_um, (i, j)
        i, j = best_k
        return PairChoice(pair_rules(i, j, best_clear), None)
    # no pair passes: report the candidate that got furthest through the rules
    stages = [(ok_straight, -fold_cos), (ok_middle, -straight_cos), (np.ones_like(ok_middle), l_prime)]
    if flat_range is not None:
        stages.insert(0, (ok_fold, -flat_range))
    for stage, score in stages:
        if stage.any():
            i, j = np.unravel_index(np.argmax(np.where(stage, score, -np.inf)), score.shape)
            return PairChoice(pair_rules(int(i), int(j), None), None)
    raise AssertionError("unreachable: candidates exist when the length rule passed")


def _pair_geometry(pts, s, s_b, s_e, half):
    """Grasp points B (at arc lengths ``s_b``) and E (``s_e``) and, for every
    pair, the cosines of the straightness and fold angles."""
    length = float(s[-1])
    # B, A, C and E, D, F at their arc lengths, interpolated along the path in one go
    arcs = np.clip(np.concatenate([s_b, s_b - half, s_b + half, s_e, s_e - half, s_e + half]), 0.0, length)
    where = np.column_stack([np.interp(arcs, s, pts[:, 0]), np.interp(arcs, s, pts[:, 1])])
    b, a, c, e, d, f = np.split(where, 6)
    # Angles are compared through their cosines (cos falls on 0..180 deg):
    # angle >= theta  <=>  cos <= cos(theta); degrees only for the reported pair.
    straight_cos, fold_cos = pair_cosines(b, a, c, e, d, f, pts[0], pts[-1])
    return b, e, straight_cos, fold_cos


def rule_values(pts: np.ndarray, s: np.ndarray, p, e1_um: np.ndarray, e2_um: np.ndarray) -> dict[str, np.ndarray]:
    """The pair rules' values for every pair of endings (e1 from the path's
    start, e2 from its end): ``middle_length``, ``straightness`` and ``fold``
    (len(e1), len(e2)) and the grasp points ``B`` (len(e1), 2), ``E``
    (len(e2), 2) in the path's units — for measuring the rules' noise."""
    e1, e2 = np.asarray(e1_um, dtype=float), np.asarray(e2_um, dtype=float)
    length = float(s[-1])
    b, e, straight_cos, fold_cos = _pair_geometry(pts, s, e1, length - e2, p.e_min_um / 2)
    return {"middle_length": length - e1[:, None] - e2[None, :],
            "straightness": np.degrees(np.arccos(np.clip(straight_cos, -1.0, 1.0))),
            "fold": np.degrees(np.arccos(np.clip(fold_cos, -1.0, 1.0))), "B": b, "E": e}


def _choose_by_margin(ok_pair, l_prime, straight_cos, fold_cos, b, e, p, clearance_at, pair_rules,
                      endings) -> PairChoice:
    """The margin-based choice (:mod:`fibrobot_core.grasp.margins`) among the
    pairs that pass every rule but clearance, which is measured lazily (a
    probe per grasp point).

    With m* the best margin of any passing pair, the pairs within one noise
    of it (and at least one noise clear, when m* allows), counted up to
    ``safe_margin``, qualify: threshold tau = min(safe, max(m* - 1, min(m*, 1))).
    Of those, the longest L', then the straightest.  Taking the longest of
    the nearly best rather than the very best keeps the choice where it was
    when noise moves the best pair along the fiber, and tau changes
    continuously with m*, so no orientation jumps to another pair."""
    noise = noises(p)
    safe = p.safe_margin
    straight_deg = np.degrees(np.arccos(np.clip(straight_cos, -1.0, 1.0)))
    fold_deg = np.degrees(np.arccos(np.clip(fold_cos, -1.0, 1.0)))
    score = np.minimum.reduce([(l_prime - p.l_min_um) / noise["middle_length"],
                               (straight_deg - p.theta_min_deg) / noise["straightness"],
                               (fold_deg - 90.0) / noise["fold"]])
    score = np.where(ok_pair, score, -np.inf)
    nb, ne = ok_pair.shape
    clear_b = np.full(nb, np.nan)
    clear_e = np.full(ne, np.nan)

    def measured(cache, points, idx):
        idx = np.atleast_1d(idx)
        for k in np.unique(idx[np.isnan(cache[idx])]):
            cache[k] = clearance_at(points[k])
        return cache[idx]

    def clear_margin(i, j):
        return (np.minimum(measured(clear_b, b, i), measured(clear_e, e, j)) - p.jaw_clearance_um) / noise["clearance"]

    def chosen(i: int, j: int) -> PairChoice:
        clear = float(min(clear_b[i], clear_e[j]))
        return PairChoice(pair_rules(i, j, clear), (b[i], e[j], endings[0][i], endings[1][j], l_prime[i, j]))

    i0, j0 = np.unravel_index(np.argmax(score), score.shape)
    if score[i0, j0] >= safe + 1 and clear_margin(i0, j0)[0] >= safe + 1:
        # m* >= safe + 1, so tau = safe: the longest L' (an anti-diagonal) of the
        # pairs safe on every rule, the straightest on it (clearance measured lazily)
        safe_pairs = score >= safe
        for diag in range(nb + ne - 1):
            i_all = np.arange(max(0, diag - ne + 1), min(nb, diag + 1))
            j_all = diag - i_all
            keep = safe_pairs[i_all, j_all]
            if not keep.any():
                continue
            i_all, j_all = i_all[keep], j_all[keep]
            ok = clear_margin(i_all, j_all) >= safe
            if ok.any():
                k = np.flatnonzero(ok)[np.argmin(straight_cos[i_all[ok], j_all[ok]])]
                return chosen(int(i_all[k]), int(j_all[k]))
    # otherwise every grasp point's clearance, and the margins in full
    clear = np.minimum(measured(clear_b, b, np.arange(nb))[:, None], measured(clear_e, e, np.arange(ne))[None, :])
    passing = ok_pair & (clear >= p.jaw_clearance_um)
    if not passing.any():
        i, j = np.unravel_index(np.argmax(np.where(ok_pair, clear, -np.inf)), clear.shape)
        return PairChoice(pair_rules(int(i), int(j), float(clear[i, j])), None)
    total = np.where(passing, np.minimum(score, (clear - p.jaw_clearance_um) / noise["clearance"]), -np.inf)
    best = float(total.max())
    tau = min(safe, max(best - 1.0, min(best, 1.0)))
    qualify = total >= tau - 1e-9
    longest = qualify & (l_prime >= np.where(qualify, l_prime, -np.inf).max() - 1e-9)
    i, j = np.unravel_index(np.argmin(np.where(longest, straight_cos, np.inf)), total.shape)
    return chosen(int(i), int(j))


def _rejected(rules: list[RuleResult]) -> WetGraspDecision:
    return WetGraspDecision(graspable=False, rules=rules, failed_rule=first_failed(rules))


def _chosen(rules, b, e, e1, e2, l_prime) -> WetGraspDecision:
    points = np.array([b, e], dtype=np.float64)
    if points[0, 1] > points[1, 1]:  # the northern point (smaller v) first: gripper N
        points = points[::-1]
        e1, e2 = e2, e1
        # the endings' rules follow the points: ending_e1 is at the first point
        by_name = {r.name: r for r in rules}
        one, two = by_name["ending_e1"], by_name["ending_e2"]
        rules = [replace(two, name="ending_e1") if r.name == "ending_e1" else
                 replace(one, name="ending_e2") if r.name == "ending_e2" else r for r in rules]
    return WetGraspDecision(
        graspable=True, rules=rules, grasp_points_px=points,
        e1_um=float(e1), e2_um=float(e2), l_prime_um=float(l_prime), failed_rule=None,
    )


def inspect_wet(objects: list[Any], *, um_per_px: float, image_shape: tuple[int, int],
                params: WetGraspParams, obstacles: list[Any] | None = None) -> list[WetGraspDecision]:
    """Decisions for every object of a frame, in the same order.  The jaws keep
    clear of ``obstacles`` (default: the objects themselves; add debris)."""
    probe = ClearanceProbe(objects if obstacles is None else obstacles, image_shape,
                           params.jaw_clearance_um / um_per_px)
    return [inspect_wet_fiber(o, um_per_px=um_per_px, params=params, clearance=probe) for o in objects]
