"""Bond grasp points for three grippers (SPEC 6.4, Table V defaults).

Two primary points on the primary fiber, one each side of the bond (for N
and S), and one secondary point on the secondary fiber (for W):

1. ``nearness``: the grasp points as close to the bond centre as the other
   rules allow (the choice, not a test);
2. ``bond_distance``: primary points at least d_p, the secondary at least
   d_s from the bond centre;
3. ``other_fiber``: each grasp point at least d_a from the other fiber;
4. ``ending``: at least d_e of fiber from each grasp point to the end of its
   branch;
5. ``straightness``: the primary points satisfy SPEC 4's rule 1 with respect
   to the line joining them, and the fiber at the secondary point runs
   within theta_max of the perpendicular to that line;
6. ``clearance``: no other object or debris particle within
   ``jaw_clearance_um`` of any grasp point (the same check as a fiber's
   grasp points: the jaws would close on it), measured by the caller's
   ``clearance_at`` (the stereo analysis measures it on the glass).

Either fiber may be the primary: both are tried, and the one whose grasp
points lie nearer the bond (rule 1) is kept.  Distances are in the glass
plane (XY of the 3D centerlines, µm).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.grasp.rules import RuleResult, first_failed
from fibrobot_core.params import param
from fibrobot_core.stereo.curves import arc_length, resample


@dataclass(frozen=True)
class BondGraspParams:
    """Table V of the thesis."""

    theta_max_deg: float = param(30.0, unit="deg", min=0.0, max=90.0, doc="straightness tolerance")
    section_um: float = param(200.0, unit="µm", min=1.0, max=5000.0, doc="grasping section along the fiber")
    d_p_um: float = param(100.0, unit="µm", min=0.0, max=10000.0, doc="primary points at least this from the bond")
    d_s_um: float = param(350.0, unit="µm", min=0.0, max=10000.0, doc="secondary point at least this from the bond")
    d_e_um: float = param(100.0, unit="µm", min=0.0, max=10000.0, doc="fiber beyond each grasp point to its end")
    d_a_um: float = param(500.0, unit="µm", min=0.0, max=10000.0, doc="each grasp point this far from the other fiber")
    step_um: float = param(5.0, unit="µm", min=0.5, max=100.0, doc="spacing of the candidate points")
    jaw_clearance_um: float = param(
        150.0, unit="µm", min=0.0, max=5000.0,
        doc="no other object or debris particle this close to a grasp point (as a fiber's jaw clearance)",
    )


@dataclass
class BondGraspDecision:
    graspable: bool
    rules: list[RuleResult]
    failed_rule: str | None
    primary: int | None = None  # which of the two fibers is the primary (0 or 1)
    primary_points_um: np.ndarray | None = None  # (2, 3)
    secondary_point_um: np.ndarray | None = None  # (3,)
    tried: list[str] = field(default_factory=list)  # why each choice of primary failed

    def to_dict(self) -> dict:
        return {"graspable": self.graspable, "failed_rule": self.failed_rule, "primary": self.primary,
                "primary_points_um": None if self.primary_points_um is None else
                np.round(self.primary_points_um, 3).tolist(),
                "secondary_point_um": None if self.secondary_point_um is None else
                np.round(self.secondary_point_um, 3).tolist(),
                "rules": [r.to_dict() for r in self.rules], "tried": self.tried}


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def _candidates(curve: np.ndarray, other: np.ndarray, centre_xy: np.ndarray, p: BondGraspParams, clearance_at):
    """Per candidate point along ``curve``: its arc length, XY, 3D point, side of the
    bond (-1 before, +1 after), distance to the bond centre, to the other fiber, to the
    end of its branch, to other objects and debris, and the fiber's direction over the
    grasping section."""
    c = resample(curve, p.step_um)
    s = arc_length(c[:, :2])
    xy = c[:, :2]
    k = int(np.argmin(np.linalg.norm(xy - centre_xy, axis=1)))
    side = np.where(np.arange(len(c)) < k, -1, 1)
    to_end = np.where(side < 0, s, s[-1] - s)
    half = p.section_um / 2
    ahead = np.column_stack([np.interp(np.minimum(s + half, s[-1]), s, xy[:, d]) for d in (0, 1)])
    behind = np.column_stack([np.interp(np.maximum(s - half, 0.0), s, xy[:, d]) for d in (0, 1)])
    return {"s": s, "xy": xy, "xyz": c, "side": side, "bond": np.linalg.norm(xy - centre_xy, axis=1),
            "other": cKDTree(resample(other, 2.0)[:, :2]).query(xy)[0], "to_end": to_end,
            "behind": behind, "ahead": ahead, "k": k,
            "clear": np.array([clearance_at(q) for q in xy], dtype=float).reshape(len(xy))}


MAX_SIDE = 400  # candidates per side of the bond, nearest first


def _primary_pair(cand, p: BondGraspParams):
    """The two primary points (indices) nearest the bond that pass rules 2-5, or the rules of the best try."""
    cos_min = np.cos(np.radians(180.0 - p.theta_max_deg))
    ok = (cand["bond"] >= p.d_p_um) & (cand["other"] >= p.d_a_um) & (cand["to_end"] >= p.d_e_um)
    if not ((ok & (cand["side"] < 0)).any() and (ok & (cand["side"] > 0)).any()):
        return None, ("primary_points", "no point on one side of the bond is far enough from the bond and the "
                                        "other fiber, and from its branch end")
    ok &= cand["clear"] >= p.jaw_clearance_um
    before = np.flatnonzero(ok & (cand["side"] < 0))[::-1]  # nearest the bond first
    after = np.flatnonzero(ok & (cand["side"] > 0))
    if len(before) == 0 or len(after) == 0:
        return None, ("clearance", f"every primary point on one side of the bond has another object or debris "
                                   f"within {p.jaw_clearance_um:g} µm")
    bi, aj = before[:MAX_SIDE], after[:MAX_SIDE]
    line = _unit(cand["xy"][aj][None, :, :] - cand["xy"][bi][:, None, :])  # (I, J, 2): B -> E
    a = _unit(cand["behind"][bi] - cand["xy"][bi])[:, None, :]  # B's outer section end, toward its branch end
    c = _unit(cand["ahead"][bi] - cand["xy"][bi])[:, None, :]  # B's inner end
    f = _unit(cand["ahead"][aj] - cand["xy"][aj])[None, :, :]  # E's outer end
    d = _unit(cand["behind"][aj] - cand["xy"][aj])[None, :, :]  # E's inner end
    # SPEC 4 rule 1 through cosines: each angle that must be >= theta_min has cos <= cos(theta_min)
    worst = np.max(np.stack([np.sum(line * a, axis=2), -np.sum(line * c, axis=2), -np.sum(line * f, axis=2),
                             np.sum(line * d, axis=2)]), axis=0)
    total = np.where(worst <= cos_min, cand["bond"][bi][:, None] + cand["bond"][aj][None, :], np.inf)
    best = None
    if np.isfinite(total).any():
        ii, jj = np.unravel_index(np.argmin(total), total.shape)
        best = (float(total[ii, jj]), int(bi[ii]), int(aj[jj]),
                float(np.degrees(np.arccos(np.clip(worst[ii, jj], -1.0, 1.0)))))
    if best is None:
        return None, ("straightness", "no pair of primary points runs straight along the line between them")
    return best[1:], None


def inspect_bond(fibers_um: tuple[np.ndarray, np.ndarray], bond_point_um, params: BondGraspParams | None = None,
                 *, clearance_at=None) -> BondGraspDecision:
    """Grasp points for the bond of the two 3D centerlines ``fibers_um``; ``clearance_at(xy_um)``
    gives the free distance around a point to other objects and debris (default: nothing nearby)."""
    p = params or BondGraspParams()
    clear = clearance_at or (lambda point: float("inf"))
    centre = np.asarray(bond_point_um, dtype=np.float64)[:2]
    tried, results, failures = [], [], []
    for primary in (0, 1):
        prim, sec = fibers_um[primary], fibers_um[1 - primary]
        cp = _candidates(prim, sec, centre, p, clear)
        pair, why = _primary_pair(cp, p)
        if pair is None:
            failures.append(why)
            tried.append(f"fiber {primary} as primary: {why[1]}")
            continue
        i, j, straight_deg = pair
        line = _unit(cp["xy"][j] - cp["xy"][i])
        cs = _candidates(sec, prim, centre, p, clear)
        direction = _unit(cs["ahead"] - cs["behind"])
        off_perpendicular = np.degrees(np.arcsin(np.clip(np.abs(direction @ line), 0.0, 1.0)))
        ok = ((cs["bond"] >= p.d_s_um) & (cs["other"] >= p.d_a_um) & (cs["to_end"] >= p.d_e_um)
              & (off_perpendicular <= p.theta_max_deg))
        why = None
        if not ok.any():
            why = ("secondary_point", "no secondary point far enough from the bond and the primary fiber, with its "
                   "branch end far enough and running across the primary line")
        elif not (ok & (cs["clear"] >= p.jaw_clearance_um)).any():
            why = ("secondary_clearance", "every secondary point has another object or debris within "
                                          f"{p.jaw_clearance_um:g} µm")
        if why is not None:
            failures.append(why)
            tried.append(f"fiber {primary} as primary: {why[1]}")
            continue
        ok &= cs["clear"] >= p.jaw_clearance_um
        m = int(np.flatnonzero(ok)[np.argmin(cs["bond"][ok])])
        rules = [
            RuleResult("bond_distance", True, float(min(cp["bond"][i], cp["bond"][j])), "µm", p.d_p_um),
            RuleResult("secondary_distance", True, float(cs["bond"][m]), "µm", p.d_s_um),
            RuleResult("other_fiber", True, float(min(cp["other"][i], cp["other"][j], cs["other"][m])), "µm",
                       p.d_a_um),
            RuleResult("ending", True, float(min(cp["to_end"][i], cp["to_end"][j], cs["to_end"][m])), "µm",
                       p.d_e_um),
            RuleResult("straightness", True, straight_deg, "deg", 180.0 - p.theta_max_deg),
            RuleResult("secondary_across", True, float(off_perpendicular[m]), "deg", p.theta_max_deg,
                       at_least=False),
            RuleResult("clearance", True, float(min(cp["clear"][i], cp["clear"][j], cs["clear"][m])), "µm",
                       p.jaw_clearance_um),
        ]
        total = cp["bond"][i] + cp["bond"][j] + cs["bond"][m]
        results.append((total, primary, cp["xyz"][[i, j]], cs["xyz"][m], rules))
    if not results:  # name the rule of the attempt that got furthest
        order = ("primary_points", "clearance", "straightness", "secondary_point", "secondary_clearance")
        name = max((f[0] for f in failures), key=order.index)
        name = "clearance" if name == "secondary_clearance" else name
        rules = [RuleResult(name, False, "; ".join(tried), "")]
        return BondGraspDecision(False, rules, first_failed(rules), tried=tried)
    _total, primary, prim_pts, sec_pt, rules = min(results, key=lambda r: r[0])
    return BondGraspDecision(True, rules, None, primary=primary, primary_points_um=prim_pts,
                             secondary_point_um=sec_pt, tried=tried)
