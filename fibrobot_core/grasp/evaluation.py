"""Agreement with a human operator (the thesis's validation of SPEC 4).

The operator lists, per image, the fibers they would grasp with their two
grasp points (CSV columns ``image,u1,v1,u2,v2``, pixels); a fiber not listed
counts as rejected by the operator.  Each operator choice is assigned to the
detected object both its grasp points lie on (nearest, within the
tolerance); per object:

- operator chose it and the algorithm chose it with grasp-point midpoints
  within the tolerance: true positive;
- operator chose it, the algorithm did not (or chose elsewhere): false negative;
- operator did not choose it and the algorithm did: false positive;
- neither, and it is a single fiber: true negative (tangles, bonds and other
  objects nobody would grasp with two grippers are not counted, so they do
  not inflate the specificity).

An operator choice near no detected object is a false negative too (a fiber
the segmentation missed), and so is a second choice on an object already
chosen (the algorithm makes one choice per fiber).  Sensitivity = TP / (TP + FN), specificity =
TN / (TN + FP); the distance between matched grasp points is the mean over
both points, paired the closer way round.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError

CSV_COLUMNS = ("image", "u1", "v1", "u2", "v2")


def read_operator_csv(path: str | Path) -> dict[str, list[np.ndarray]]:
    """Operator choices per image name (the file name, without folders)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise BadInputError(f"cannot read operator file {path}: {exc.strerror or exc}") from exc
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip().lower() for c in rows[0]] != list(CSV_COLUMNS):
        raise BadInputError(f"{path}: the first line must be the header {','.join(CSV_COLUMNS)}")
    choices: dict[str, list[np.ndarray]] = {}
    for number, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(CSV_COLUMNS):
            raise BadInputError(f"{path}, line {number}: expected 5 columns {','.join(CSV_COLUMNS)}, got {len(row)}")
        try:
            coords = np.array([float(c) for c in row[1:]], dtype=np.float64)
        except ValueError:
            raise BadInputError(f"{path}, line {number}: u1,v1,u2,v2 must be numbers (pixels), got {row[1:]}") from None
        if not np.all(np.isfinite(coords)):
            raise BadInputError(f"{path}, line {number}: coordinates must be finite numbers")
        choices.setdefault(Path(row[0].strip()).name, []).append(coords.reshape(2, 2))
    return choices


@dataclass
class Agreement:
    tp: int = 0
    fn: int = 0
    fp: int = 0
    tn: int = 0
    distances_um: list[float] = field(default_factory=list)

    def add(self, other: Agreement) -> None:
        self.tp += other.tp
        self.fn += other.fn
        self.fp += other.fp
        self.tn += other.tn
        self.distances_um.extend(other.distances_um)

    @property
    def sensitivity(self) -> float | None:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else None

    @property
    def specificity(self) -> float | None:
        return self.tn / (self.tn + self.fp) if self.tn + self.fp else None

    @property
    def mean_distance_um(self) -> float | None:
        return float(np.mean(self.distances_um)) if self.distances_um else None

    def to_dict(self) -> dict:
        def r(x):
            return None if x is None else round(x, 4)

        return {"tp": self.tp, "fn": self.fn, "fp": self.fp, "tn": self.tn,
                "sensitivity": r(self.sensitivity), "specificity": r(self.specificity),
                "mean_grasp_point_distance_um": r(self.mean_distance_um)}


def _distance_to_object_px(obj, point: np.ndarray) -> float:
    u0, v0, _u1, _v1 = obj.bbox_px
    rows, cols = np.nonzero(obj.mask)
    if rows.size == 0:
        return float("inf")
    return float(np.hypot(cols + u0 - point[0], rows + v0 - point[1]).min())


def pair_distance_px(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance of two grasp-point pairs (2, 2), paired the closer way."""
    straight = np.hypot(*(a - b).T).mean()
    crossed = np.hypot(*(a - b[::-1]).T).mean()
    return float(min(straight, crossed))


def compare_with_operator(objects, operator_choices: list[np.ndarray], *, um_per_px: float,
                          tolerance_um: float = 150.0) -> Agreement:
    """Score one image's wet-mode objects against the operator's choices."""
    tol_px = tolerance_um / um_per_px
    chosen_by_operator: dict[int, np.ndarray] = {}
    out = Agreement()
    for pts in operator_choices:
        # the fiber meant is the one both grasp points lie on (a curved
        # fiber's midpoint can be off the fiber)
        dists = [(max(_distance_to_object_px(o, pts[0]), _distance_to_object_px(o, pts[1])), o.id)
                 for o in objects]
        near = [d for d in dists if d[0] <= tol_px]
        if not near:
            out.fn += 1  # the operator's fiber was not detected at all
            continue
        obj_id = min(near)[1]
        if obj_id in chosen_by_operator:
            out.fn += 1  # a second choice on the same fiber cannot be matched
            continue
        chosen_by_operator[obj_id] = pts
    for obj in objects:
        grasp = obj.wet_grasp
        algo = grasp is not None and grasp.graspable
        op = chosen_by_operator.get(obj.id)
        if op is not None:
            if algo and np.hypot(*(op.mean(axis=0) - grasp.grasp_points_px.mean(axis=0))) <= tol_px:
                out.tp += 1
                out.distances_um.append(pair_distance_px(op, grasp.grasp_points_px) * um_per_px)
            else:
                out.fn += 1
        elif algo:
            out.fp += 1
        elif obj.object_class == "fiber":
            out.tn += 1
    return out
