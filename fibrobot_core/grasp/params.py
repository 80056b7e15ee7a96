"""Parameters of the grasp-point rules (SPEC 4; Fibrobot I's SG-06-EX grippers)."""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.errors import ParameterError
from fibrobot_core.params import param


@dataclass(frozen=True)
class PairRuleParams:
    """The pair rules shared by wet and dry fibers.  Defaults for Fibrobot I:
    SG-06-EX grippers with 100 µm tips, opening up to 1 mm."""

    theta_min_deg: float = param(
        150.0, unit="deg", min=90.0, max=180.0,
        doc="straightness: the fiber runs within 180 - theta_min of the grasp line at both points",
    )
    e_min_um: float = param(
        200.0, unit="µm", min=1.0, max=10000.0,
        doc="shortest ending (fiber end to grasp point) and the grasping section's length",
    )
    e_max_um: float = param(600.0, unit="µm", min=1.0, max=20000.0, doc="longest ending")
    l_min_um: float = param(400.0, unit="µm", min=0.0, max=50000.0, doc="shortest middle section L'")
    jaw_clearance_um: float = param(
        150.0, unit="µm", min=0.0, max=5000.0, doc="no other object this close to a grasp point",
    )
    candidate_step_um: float = param(
        5.0, unit="µm", min=0.5, max=100.0, doc="spacing of the candidate grasp points along the fiber",
    )
    smoothing_um: float = param(
        10.0, unit="µm", min=0.0, max=200.0,
        doc="the skeleton path is smoothed over this length before measuring arc length and angles",
    )

    #: the TOML table these rules are read from (named in the cross-field check's message)
    TABLE = "grasp_wet"

    def check(self) -> None:
        if self.e_min_um > self.e_max_um:
            t = self.TABLE
            raise ParameterError(f"{t}.e_min_um ({self.e_min_um:g}) must not exceed {t}.e_max_um ({self.e_max_um:g})")


#: Where the noise defaults come from: ``python benchmarks/bench_rule_noise.py``
#: (docs/benchmarks.md#wet-fiber-decisions-the-rules-noise): the 95th
#: percentile, over the candidate pairs of generated fibers, of the range of a
#: rule's value across the frame's four 90-degree rotations and sub-pixel shifts.
NOISE_SOURCE = "benchmarks/bench_rule_noise.py"


@dataclass(frozen=True)
class WetGraspParams(PairRuleParams):
    """The wet-fiber rules (SPEC 4) and how stable a decision must be.

    A pair's margin to a rule is its slack over the rule's measurement noise
    (unit-free; :mod:`fibrobot_core.grasp.margins`); a fiber whose best pair
    has a margin under 1 is borderline."""

    noise_length_um: float = param(
        7.5, unit="µm", min=0.01, max=1000.0,
        doc=f"measurement noise of the fiber's length (the length rule's margin unit; from {NOISE_SOURCE})",
    )
    noise_middle_length_um: float = param(
        7.5, unit="µm", min=0.01, max=1000.0,
        doc=f"measurement noise of L' (the middle_length rule's margin unit; from {NOISE_SOURCE})",
    )
    noise_straightness_deg: float = param(
        1.4, unit="deg", min=0.001, max=30.0,
        doc=f"measurement noise of the straightness angle (its margin unit; from {NOISE_SOURCE})",
    )
    noise_fold_deg: float = param(
        1.8, unit="deg", min=0.001, max=30.0,
        doc=f"measurement noise of the fold angle (its margin unit; from {NOISE_SOURCE})",
    )
    noise_clearance_um: float = param(
        4.5, unit="µm", min=0.01, max=1000.0,
        doc=f"measurement noise of the free distance around a grasp point (its margin unit; from {NOISE_SOURCE})",
    )
    safe_margin: float = param(
        1.5, unit="", min=1.0, max=100.0,
        doc="a pair this many noises clear of every threshold is as safe as any: among such pairs the "
            "longest L' is chosen, then the straightest",
    )
    allow_borderline: bool = param(
        False, unit="",
        doc="a borderline fiber (best margin under one noise) may be graspable; by default it is not",
    )


#: Where the dry-fiber defaults come from (docs/stereo.md#dry-fiber-defaults lists each with its reason)
TABLE_V = "the thesis's Table V (its grasping test on Fibrobot II with the SG-1730-M grippers; SPEC 6.4)"


@dataclass(frozen=True)
class DryGraspParams(PairRuleParams):
    """Dry fibers on Fibrobot II (SG-1730-M, jaws 250 µm thick, opening 0-1 mm; SPEC 1, 6.3): the 2D
    pair rules on the 3D centerline's XY, plus flatness of each grasping section, and a limit on how
    uncertain the reconstruction may be there.  Defaults of their own, not Fibrobot I's SG-06-EX ones;
    each says where it comes from, and the ones marked "assumed" are our own choice, to be tuned on a
    rig (each decision's rules record their values, thresholds and slack: docs/stereo.md#dry-fiber-defaults)."""

    TABLE = "grasp_dry"

    theta_min_deg: float = param(
        150.0, unit="deg", min=90.0, max=180.0,
        doc=f"straightness: the fiber runs within 180 - theta_min of the grasp line (180 - theta_max 30 of {TABLE_V})",
    )
    e_min_um: float = param(
        200.0, unit="µm", min=1.0, max=10000.0,
        doc=f"shortest ending and the grasping section's length (the grasping section of {TABLE_V}; SPEC 8)",
    )
    e_max_um: float = param(
        1000.0, unit="µm", min=1.0, max=20000.0,
        doc="longest ending (assumed: a dry fiber's ends curl and twist, SPEC 6.1, so its straight, flat "
            "grasping sections lie farther in than a wet fiber's 600 µm)",
    )
    l_min_um: float = param(
        550.0, unit="µm", min=0.0, max=50000.0,
        doc="shortest middle section L' (Fibrobot I's 400 µm left 300 µm of free fiber between its 100 µm "
            "tips; the same 300 µm between two 250 µm SG-1730-M jaws is 300 + 2 x 125)",
    )
    jaw_clearance_um: float = param(
        250.0, unit="µm", min=0.0, max=5000.0,
        doc="no other object this close to a grasp point (the open jaws' footprint: 125 µm each side along "
            "the fiber for a 250 µm jaw, 125 µm across at the 250 µm approach opening, corner 177 µm, plus "
            "the jaw plate: assumed)",
    )
    candidate_step_um: float = param(
        5.0, unit="µm", min=0.5, max=100.0,
        doc="spacing of the candidate grasp points along the fiber (as Table V's bonds: step_um)",
    )
    smoothing_um: float = param(
        10.0, unit="µm", min=0.0, max=200.0,
        doc="the centerline is smoothed over this length before measuring arc length and angles "
            "(its points are 10 µm apart at most: stereo reconstruction)",
    )
    max_section_height_range_um: float = param(
        40.0, unit="µm", min=0.0, max=1000.0,
        doc="flatness: the centerline's height varies at most this much over each grasping section (SPEC 6.3)",
    )
    max_uncertainty_um: float = param(
        15.0, unit="µm", min=0.1, max=1000.0,
        doc="the reconstruction's uncertainty at a grasp point may not exceed this (the jaw bottom goes "
            "8 µm below the centerline, within 5-20 µm above the glass: motion.jaw_bottom_*)",
    )
