"""Dry-fiber grasp pairs in 3D (SPEC 6.3): the pair rules of SPEC 4 on the
XY of the reconstructed centerline, plus ``flatness`` (each grasping
section's height range at most ``max_section_height_range_um``) and
``certainty`` (the reconstruction's uncertainty at both grasp points at
most ``max_uncertainty_um``).  Grasp points come out in 3D, in the frame of
the camera matrices the fiber was reconstructed with.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.grasp.params import DryGraspParams
from fibrobot_core.grasp.rules import RuleResult, first_failed
from fibrobot_core.grasp.wet import choose_pair
from fibrobot_core.stereo.curves import arc_length


@dataclass
class DryGraspDecision:
    graspable: bool
    rules: list[RuleResult]
    failed_rule: str | None
    grasp_points_um: np.ndarray | None = None  # (2, 3): B (ending e1) then E, in the centerline's order
    e1_um: float | None = None
    e2_um: float | None = None
    l_prime_um: float | None = None
    explanation: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"graspable": self.graspable, "failed_rule": self.failed_rule,
                "grasp_points_3d_um": None if self.grasp_points_um is None else np.round(self.grasp_points_um,
                                                                                          3).tolist(),
                "e1_um": self.e1_um, "e2_um": self.e2_um, "l_prime_um": self.l_prime_um,
                "rules": [r.to_dict() for r in self.rules]}


def inspect_dry_fiber(reconstruction, params: DryGraspParams | None = None, *,
                      clearance_at=None) -> DryGraspDecision:
    """The grasp pair of a reconstructed fiber (a
    :class:`~fibrobot_core.stereo.CurveReconstruction`); ``clearance_at(xy_um)``
    gives the free distance around a point (default: nothing nearby)."""
    p = params or DryGraspParams()
    rules = [RuleResult("reconstruction", reconstruction.reason is None, reconstruction.reason or "consistent", "")]
    if not rules[0].passed:
        return _rejected(rules)
    xyz = reconstruction.centerline_um
    s = arc_length(xyz[:, :2])  # along the fiber as the jaws see it from above
    length = float(s[-1]) if len(s) else 0.0
    rules.append(RuleResult("length", length >= 2 * p.e_min_um + p.l_min_um, length, "µm", 2 * p.e_min_um + p.l_min_um))
    if not rules[-1].passed:
        return _rejected(rules)
    keep = np.concatenate([[True], np.diff(s) > 0])
    xyz, s, sigma = xyz[keep], s[keep], reconstruction.uncertainty_um[keep]

    def height_range(arcs: np.ndarray, half: float) -> np.ndarray:
        out = np.empty(len(arcs))
        for k, a in enumerate(arcs):
            inside = (s >= a - half) & (s <= a + half)
            z = np.concatenate([xyz[inside, 2], np.interp([a - half, a + half], s, xyz[:, 2])])
            out[k] = float(z.max() - z.min())
        return out

    clear = clearance_at or (lambda point: float("inf"))
    choice = choose_pair(xyz[:, :2], s, p, clear, section_range=height_range,
                         max_section_range_um=p.max_section_height_range_um)
    rules += choice.rules
    if choice.chosen is None:
        return _rejected(rules)
    _b, _e, e1, e2, l_prime = choice.chosen
    s_b, s_e = e1, length - e2
    points = np.array([[np.interp(a, s, xyz[:, k]) for k in range(3)] for a in (s_b, s_e)])
    worst = float(max(np.interp(s_b, s, sigma), np.interp(s_e, s, sigma)))
    rules.append(RuleResult("certainty", worst <= p.max_uncertainty_um, worst, "µm", p.max_uncertainty_um,
                            at_least=False))
    if not rules[-1].passed:
        return _rejected(rules)
    return DryGraspDecision(graspable=True, rules=rules, failed_rule=None, grasp_points_um=points,
                            e1_um=float(e1), e2_um=float(e2), l_prime_um=float(l_prime))


def _rejected(rules: list[RuleResult]) -> DryGraspDecision:
    return DryGraspDecision(graspable=False, rules=rules, failed_rule=first_failed(rules))
