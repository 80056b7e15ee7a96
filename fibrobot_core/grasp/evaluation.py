"""Agreement with a human operator (the thesis's validation of SPEC 4).

The operator lists, per image, the fibers they would grasp with their two
grasp points (CSV columns ``image,u1,v1,u2,v2``, pixels); an object not
listed counts as rejected by the operator.  Two figures, kept apart:

**The classification, per object.**  Each operator row is assigned to the
detected object both its grasp points lie on (each within ``tolerance_um``
of the object's pixels; the nearest such object).  Then every detected
object is one case, whatever its class:

- the operator listed it and the algorithm judged it graspable: true positive
  (wherever on it either put the grasp points);
- listed, not graspable (rejected, or borderline): false negative;
- not listed, graspable: false positive;
- not listed, not graspable: true negative — tangles, bonds and fragments
  included: the operator rejected them too, by not listing them.

A row whose points lie on no detected object is a false negative (a fiber
the operator would grasp that the segmentation missed); a second row on an
object already listed adds no case (``repeated_rows``).
Sensitivity = TP / (TP + FN), specificity = TN / (TN + FP).

**The grasp points**, on the objects both chose (the true positives): the
distance between the operator's and the algorithm's pair, the mean over
both points, paired the closer way round.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.grasp.operator_csv import (  # noqa: F401 - the reader's names, here since before the bond form
    CSV_COLUMNS,
    MAX_OPERATOR_CSV_BYTES,
    read_operator_csv,
)


@dataclass
class Agreement:
    tp: int = 0
    fn: int = 0
    fp: int = 0
    tn: int = 0
    distances_um: list[float] = field(default_factory=list)
    repeated_rows: int = 0  # operator rows on an object already listed (not cases)

    def add(self, other: Agreement) -> None:
        self.tp += other.tp
        self.fn += other.fn
        self.fp += other.fp
        self.tn += other.tn
        self.distances_um.extend(other.distances_um)
        self.repeated_rows += other.repeated_rows

    @property
    def sensitivity(self) -> float | None:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else None

    @property
    def specificity(self) -> float | None:
        return self.tn / (self.tn + self.fp) if self.tn + self.fp else None

    @property
    def mean_distance_um(self) -> float | None:
        return float(np.mean(self.distances_um)) if self.distances_um else None

    @property
    def median_distance_um(self) -> float | None:
        return float(np.median(self.distances_um)) if self.distances_um else None

    def to_dict(self) -> dict:
        def r(x):
            return None if x is None else round(x, 4)

        return {"tp": self.tp, "fn": self.fn, "fp": self.fp, "tn": self.tn,
                "sensitivity": r(self.sensitivity), "specificity": r(self.specificity),
                "mean_grasp_point_distance_um": r(self.mean_distance_um),
                "median_grasp_point_distance_um": r(self.median_distance_um),
                "grasp_point_pairs": len(self.distances_um), "repeated_rows": self.repeated_rows}


def _distances_to_object_px(obj, choices: np.ndarray, tol_px: float) -> np.ndarray:
    """For each choice (n, k, 2), the largest of its k grasp points' distances to the
    nearest pixel of ``obj``; inf where that is over ``tol_px``.  The object's pixels
    are read once, and only the choices within its box (grown by the tolerance) are
    measured, through a k-d tree of its pixels."""
    out = np.full(len(choices), np.inf)
    u0, v0, _u1, _v1 = obj.bbox_px
    rows, cols = np.nonzero(obj.mask)
    if rows.size == 0 or not len(choices):
        return out
    pixels = np.column_stack([cols + u0, rows + v0]).astype(np.float64)
    lo, hi = pixels.min(axis=0) - tol_px, pixels.max(axis=0) + tol_px
    inside = np.all((choices >= lo) & (choices <= hi), axis=(1, 2))
    if not inside.any():
        return out
    points = choices[inside].reshape(-1, 2)
    bound = tol_px * (1 + 1e-9) + 1e-9  # the tree's bound is strict; the tolerance includes its edge
    d, _ = cKDTree(pixels).query(points, distance_upper_bound=bound)
    d = d.reshape(-1, choices.shape[1]).max(axis=1)
    d[d > tol_px] = np.inf
    out[inside] = d
    return out


def pair_distance_px(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance of two grasp-point pairs (2, 2), paired the closer way."""
    straight = np.hypot(*(a - b).T).mean()
    crossed = np.hypot(*(a - b[::-1]).T).mean()
    return float(min(straight, crossed))


def _assign(objects, choices: np.ndarray, tol_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The object each choice (n, k, 2) is on, and the distance: the object all its points lie on
    (a curved fiber's midpoint can be off the fiber), the nearest such, the lower id on a tie; -1 and
    inf for a choice on none."""
    best = np.full(len(choices), np.inf)
    best_id = np.full(len(choices), -1, dtype=np.int64)
    for obj in objects:
        d = _distances_to_object_px(obj, choices, tol_px)
        better = (d < best) | ((d == best) & np.isfinite(d) & (obj.id < best_id))
        best[better], best_id[better] = d[better], obj.id
    return best_id, best


def compare_with_operator(objects, operator_choices: list[np.ndarray], *, um_per_px: float,
                          tolerance_um: float = 150.0) -> Agreement:
    """Score one image's wet-mode objects against the operator's choices;
    ``tolerance_um``: how far from an object's pixels an operator's grasp
    point may lie and still be on it."""
    chosen_by_operator: dict[int, np.ndarray] = {}
    out = Agreement()
    choices = np.asarray(operator_choices, dtype=np.float64).reshape(-1, 2, 2)
    best_id, best = _assign(objects, choices, tolerance_um / um_per_px)
    for pts, obj_id, d in zip(choices, best_id.tolist(), best):
        if not np.isfinite(d):
            out.fn += 1  # the operator's fiber was not detected at all
            continue
        if obj_id in chosen_by_operator:
            out.repeated_rows += 1  # the object is one case however often it is listed
            continue
        chosen_by_operator[obj_id] = pts
    for obj in objects:
        grasp = obj.wet_grasp
        algo = grasp is not None and grasp.graspable
        op = chosen_by_operator.get(obj.id)
        if op is not None and algo:
            out.tp += 1
            out.distances_um.append(pair_distance_px(op, grasp.grasp_points_px) * um_per_px)
        elif op is not None:
            out.fn += 1
        elif algo:
            out.fp += 1
        else:
            out.tn += 1  # every object the operator did not list, tangles included
    return out


@dataclass
class BondAgreement:
    """The operator's bonds (rows with three points) against the objects of one view: the 2D
    analysis classes objects but chooses bond grasp points only in 3D (SPEC 6.4), so what is scored
    is whether the operator's bond was found as a bond."""

    marked: int = 0  # bonds the operator marked (a second row on the same object is not counted)
    found: int = 0  # ... on an object the analysis classed "bond"
    other_class: dict[str, int] = field(default_factory=dict)  # ... on an object of another class
    missed: int = 0  # ... on no detected object
    not_marked: int = 0  # objects classed "bond" no row was on
    repeated_rows: int = 0

    def add(self, other: BondAgreement) -> None:
        self.marked += other.marked
        self.found += other.found
        for k, n in other.other_class.items():
            self.other_class[k] = self.other_class.get(k, 0) + n
        self.missed += other.missed
        self.not_marked += other.not_marked
        self.repeated_rows += other.repeated_rows

    @property
    def found_fraction(self) -> float | None:
        return self.found / self.marked if self.marked else None

    def to_dict(self) -> dict:
        f = self.found_fraction
        return {"marked": self.marked, "found_as_bond": self.found, "found_as_other": dict(self.other_class),
                "missed": self.missed, "bonds_not_marked": self.not_marked,
                "found_fraction": None if f is None else round(f, 4), "repeated_rows": self.repeated_rows}


def compare_bonds_with_operator(objects, operator_bonds: list[np.ndarray], *, um_per_px: float,
                                tolerance_um: float = 150.0) -> BondAgreement:
    """Score one image's objects against the operator's bonds (3, 2) each: primary, primary,
    secondary, all three on the bond's object within ``tolerance_um``."""
    out = BondAgreement()
    choices = np.asarray(operator_bonds, dtype=np.float64).reshape(-1, 3, 2)
    best_id, _ = _assign(objects, choices, tolerance_um / um_per_px)
    classes = {obj.id: obj.object_class for obj in objects}
    marked: set[int] = set()
    for obj_id in best_id.tolist():
        if obj_id < 0:
            out.marked += 1
            out.missed += 1
            continue
        if obj_id in marked:
            out.repeated_rows += 1
            continue
        marked.add(obj_id)
        out.marked += 1
        if classes[obj_id] == "bond":
            out.found += 1
        else:
            out.other_class[classes[obj_id]] = out.other_class.get(classes[obj_id], 0) + 1
    out.not_marked = sum(c == "bond" and i not in marked for i, c in classes.items())
    return out
