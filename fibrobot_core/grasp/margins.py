"""Margins of a grasp decision to the rules' thresholds, and borderline fibers.

A rule's value is measured on pixels, so it wobbles with how the fiber
happens to lie on the pixel grid (its rotation, a sub-pixel shift).  A
decision that sits at a threshold flips with that wobble.  So each rule's
slack is counted in units of its measurement noise, which makes it unit-free
and comparable across rules:

==================  =====================================  ========================
rule                slack (value - threshold)              noise parameter
==================  =====================================  ========================
``length``          length - (2 e_min + l_min)             ``noise_length_um``
``middle_length``   L' - l_min                             ``noise_middle_length_um``
``straightness``    straightness angle - theta_min         ``noise_straightness_deg``
``fold``            fold angle - 90 deg                    ``noise_fold_deg``
``clearance``       free distance - jaw clearance          ``noise_clearance_um``
==================  =====================================  ========================

margin = slack / noise.  A pair's margin is its smallest rule margin (the
length rule's is the fiber's, the same for every pair).  The endings e1, e2
are not measured but placed: the search puts the grasp points at those arc
lengths from the tips, so their rules hold by construction and carry no
margin (the tips' own error is the length's).

Choice (:func:`fibrobot_core.grasp.wet.choose_pair`): among the pairs that
pass every rule, those within one noise of the best margin, counted up to
``safe_margin`` (1.5 noises: past that a rule decides alike in every view;
more would move more grasp points away from e_min, and each such move is
itself noisy); of those, the longest L', then the straightest.
Borderline: the chosen pair's margin is under 1 — a rule is within one noise
of its threshold, so another orientation of the same frame may decide
otherwise.  A borderline fiber is not graspable unless ``allow_borderline``.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the rules whose values are measured and compared with a threshold, in the order checked
MARGIN_RULES = ("length", "middle_length", "straightness", "fold", "clearance")


def thresholds(p) -> dict[str, float]:
    """Each margin rule's threshold (``p``: :class:`~fibrobot_core.grasp.params.WetGraspParams`)."""
    return {"length": 2 * p.e_min_um + p.l_min_um, "middle_length": p.l_min_um,
            "straightness": p.theta_min_deg, "fold": 90.0, "clearance": p.jaw_clearance_um}


def noises(p) -> dict[str, float]:
    """Each margin rule's measurement noise (the unit of its margin)."""
    return {"length": p.noise_length_um, "middle_length": p.noise_middle_length_um,
            "straightness": p.noise_straightness_deg, "fold": p.noise_fold_deg,
            "clearance": p.noise_clearance_um}


def margin(rule: str, value: float, p) -> float:
    """``rule``'s margin at ``value``: the slack in units of the rule's noise."""
    return (float(value) - thresholds(p)[rule]) / noises(p)[rule]


@dataclass(frozen=True)
class Margins:
    """The margin of each rule at a decision's chosen pair."""

    by_rule: dict[str, float]

    @classmethod
    def of(cls, values: dict[str, float], p) -> Margins:
        return cls({r: margin(r, values[r], p) for r in MARGIN_RULES if r in values})

    @property
    def nearest_rule(self) -> str:
        """The rule nearest its threshold (the smallest margin; the first checked on a tie)."""
        return min(self.by_rule, key=lambda r: (self.by_rule[r], MARGIN_RULES.index(r)))

    @property
    def smallest(self) -> float:
        return self.by_rule[self.nearest_rule]

    @property
    def borderline(self) -> bool:
        return self.smallest < 1.0
