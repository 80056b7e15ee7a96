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

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import read_limited

CSV_COLUMNS = ("image", "u1", "v1", "u2", "v2")

#: an operator's CSV larger than this is refused unread (a million rows are about 40 MB)
MAX_OPERATOR_CSV_BYTES = 64 * 1024 * 1024


def read_operator_csv(path: str | Path, *, max_bytes: int = MAX_OPERATOR_CSV_BYTES) -> dict[str, list[np.ndarray]]:
    """Operator choices per image name (the file name, without folders)."""
    path = Path(path)
    data = read_limited(path, "operator file", max_bytes)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise BadInputError(f"operator file {path} is not UTF-8 text (byte {exc.start}); save it as UTF-8 "
                            "CSV") from exc
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip().lower() for c in rows[0]] != list(CSV_COLUMNS):
        raise BadInputError(f"{path}: the first line must be the header {','.join(CSV_COLUMNS)}")
    values: list[list[float]] = []
    lines: list[int] = []  # the line of each value row
    images: list[str] = []
    names: dict[str, str] = {}  # the CSV's image column -> the file name (a few distinct values, many rows)
    for number, row in enumerate(rows[1:], start=2):
        try:
            if len(row) != len(CSV_COLUMNS):
                raise IndexError
            values.append([float(row[1]), float(row[2]), float(row[3]), float(row[4])])
        except (IndexError, ValueError):
            if all(not c.strip() for c in row):
                continue  # a blank line
            if len(row) != len(CSV_COLUMNS):
                raise BadInputError(f"{path}, line {number}: expected 5 columns {','.join(CSV_COLUMNS)}, "
                                    f"got {len(row)}") from None
            raise BadInputError(f"{path}, line {number}: u1,v1,u2,v2 must be numbers (pixels), got {row[1:]}") from None
        lines.append(number)
        name = names.get(row[0])
        if name is None:
            name = names[row[0]] = Path(row[0].strip()).name
        images.append(name)
    coords = np.array(values, dtype=np.float64).reshape(-1, 2, 2)
    finite = np.isfinite(coords).all(axis=(1, 2))
    if not finite.all():
        raise BadInputError(f"{path}, line {lines[int(np.argmin(finite))]}: coordinates must be finite numbers")
    choices: dict[str, list[np.ndarray]] = {}
    for name, pts in zip(images, coords):
        choices.setdefault(name, []).append(pts)
    return choices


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
    """For each choice (n, 2, 2), the larger of its two grasp points' distances to the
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
    d = d.reshape(-1, 2).max(axis=1)
    d[d > tol_px] = np.inf
    out[inside] = d
    return out


def pair_distance_px(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance of two grasp-point pairs (2, 2), paired the closer way."""
    straight = np.hypot(*(a - b).T).mean()
    crossed = np.hypot(*(a - b[::-1]).T).mean()
    return float(min(straight, crossed))


def compare_with_operator(objects, operator_choices: list[np.ndarray], *, um_per_px: float,
                          tolerance_um: float = 150.0) -> Agreement:
    """Score one image's wet-mode objects against the operator's choices;
    ``tolerance_um``: how far from an object's pixels an operator's grasp
    point may lie and still be on it."""
    tol_px = tolerance_um / um_per_px
    chosen_by_operator: dict[int, np.ndarray] = {}
    out = Agreement()
    choices = np.asarray(operator_choices, dtype=np.float64).reshape(-1, 2, 2)
    # the fiber meant is the one both grasp points lie on (a curved fiber's midpoint can
    # be off the fiber): the nearest such object, the lower id on a tie
    best = np.full(len(choices), np.inf)
    best_id = np.full(len(choices), -1, dtype=np.int64)
    for obj in objects:
        d = _distances_to_object_px(obj, choices, tol_px)
        better = (d < best) | ((d == best) & np.isfinite(d) & (obj.id < best_id))
        best[better], best_id[better] = d[better], obj.id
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
