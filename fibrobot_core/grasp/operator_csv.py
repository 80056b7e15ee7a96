"""The operator's CSV: the grasp choices a person made, per image, that
``fibrobot evaluate`` scores the algorithm against (SPEC 4's validation).

One row per object the operator would grasp; pixels, u = column, v = row,
origin top-left, pixel centres at integers (SPEC 2); ``image`` is the file
name (folders are dropped on reading, so a stereo pair's two files are two
images).  Two forms, the second a compatible extension of the first:

- ``image,u1,v1,u2,v2``: fibers only, the two grasp points of each;
- ``image,u1,v1,u2,v2,u3,v3``: a fiber leaves u3,v3 empty; a bond fills
  them: points 1 and 2 on the primary fiber (grippers N and S), point 3 on
  the secondary fiber (gripper W), SPEC 6.4.

A file with no bonds is written in the first form, so that older readers
still take it.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import read_limited

CSV_COLUMNS = ("image", "u1", "v1", "u2", "v2")
BOND_CSV_COLUMNS = (*CSV_COLUMNS, "u3", "v3")

#: an operator's CSV larger than this is refused unread (a million rows are about 40 MB)
MAX_OPERATOR_CSV_BYTES = 64 * 1024 * 1024

FIBER, BOND = "fiber", "bond"
POINTS_PER_KIND = {FIBER: 2, BOND: 3}


@dataclass
class OperatorChoices:
    """What an operator's CSV holds: ``rows`` in the file's order as (image name, kind, points (n, 2)),
    and the same points by image: ``fibers`` (2, 2) and ``bonds`` (3, 2) each."""

    rows: list[tuple[str, str, np.ndarray]] = field(default_factory=list)
    fibers: dict[str, list[np.ndarray]] = field(default_factory=dict)
    bonds: dict[str, list[np.ndarray]] = field(default_factory=dict)

    def images(self) -> set[str]:
        return set(self.fibers) | set(self.bonds)


def read_operator_file(path: str | Path, *, max_bytes: int = MAX_OPERATOR_CSV_BYTES) -> OperatorChoices:
    """Both forms; :class:`BadInputError` naming the line and what is wrong with it."""
    path = Path(path)
    data = read_limited(path, "operator file", max_bytes)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise BadInputError(f"operator file {path} is not UTF-8 text (byte {exc.start}); save it as UTF-8 "
                            "CSV") from exc
    rows = list(csv.reader(text.splitlines()))
    header = [c.strip().lower() for c in rows[0]] if rows else []
    if header == list(CSV_COLUMNS):
        columns = CSV_COLUMNS
    elif header == list(BOND_CSV_COLUMNS):
        columns = BOND_CSV_COLUMNS
    else:
        raise BadInputError(f"{path}: the first line must be the header {','.join(CSV_COLUMNS)} (fibers) or "
                            f"{','.join(BOND_CSV_COLUMNS)} (fibers and bonds)")
    with_bonds = columns is BOND_CSV_COLUMNS
    values: list[list[float]] = []
    lines: list[int] = []  # the line of each value row
    kinds: list[str] = []
    images: list[str] = []
    names: dict[str, str] = {}  # the CSV's image column -> the file name (a few distinct values, many rows)
    for number, row in enumerate(rows[1:], start=2):
        if all(not c.strip() for c in row):
            continue  # a blank line
        n = len(row)
        if n != len(columns) and not (with_bonds and n == len(CSV_COLUMNS)):  # a fiber may leave out u3,v3
            raise BadInputError(f"{path}, line {number}: expected {len(columns)} columns {','.join(columns)}, "
                                f"got {n}")
        bond = n == len(BOND_CSV_COLUMNS) and bool(row[5].strip() or row[6].strip())
        try:
            if bond:
                values.append([float(c) for c in row[1:7]])
            else:
                values.append([float(row[1]), float(row[2]), float(row[3]), float(row[4]), 0.0, 0.0])
        except ValueError:
            which = "u1,v1,u2,v2,u3,v3" if bond else "u1,v1,u2,v2"
            half = " (a bond fills both u3 and v3, a fiber neither)" if bond and not (row[5].strip()
                                                                                       and row[6].strip()) else ""
            raise BadInputError(f"{path}, line {number}: {which} must be numbers (pixels), got "
                                f"{row[1:7] if bond else row[1:5]}{half}") from None
        if not row[0].strip():
            raise BadInputError(f"{path}, line {number}: the image column is empty; name the image file the "
                                "points are on")
        lines.append(number)
        kinds.append(BOND if bond else FIBER)
        name = names.get(row[0])
        if name is None:
            name = names[row[0]] = Path(row[0].strip()).name
        images.append(name)
    coords = np.array(values, dtype=np.float64).reshape(-1, 3, 2)
    finite = np.isfinite(coords).all(axis=(1, 2))
    if not finite.all():
        raise BadInputError(f"{path}, line {lines[int(np.argmin(finite))]}: coordinates must be finite numbers")
    out = OperatorChoices()
    for name, kind, pts in zip(images, kinds, coords):
        pts = pts[:POINTS_PER_KIND[kind]]
        out.rows.append((name, kind, pts))
        (out.bonds if kind == BOND else out.fibers).setdefault(name, []).append(pts)
    return out


def read_operator_csv(path: str | Path, *, max_bytes: int = MAX_OPERATOR_CSV_BYTES) -> dict[str, list[np.ndarray]]:
    """The fibers' grasp-point pairs (2, 2) per image name (the file name, without folders); a file's
    bonds are in :func:`read_operator_file`."""
    return read_operator_file(path, max_bytes=max_bytes).fibers


def _number(x: float) -> str:
    """A pixel coordinate as written: a tenth of a pixel is finer than any click."""
    return f"{round(float(x), 2):g}"


def operator_csv_text(rows) -> str:
    """``rows``: (image name, kind, points (n, 2)) in the order to write; the fibers-only form when no
    row is a bond."""
    rows = list(rows)
    with_bonds = any(kind == BOND for _, kind, _ in rows)
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(BOND_CSV_COLUMNS if with_bonds else CSV_COLUMNS)
    for image, kind, points in rows:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if kind not in POINTS_PER_KIND or len(pts) != POINTS_PER_KIND[kind]:
            raise BadInputError(f"{image}: a {kind} has {POINTS_PER_KIND.get(kind, '?')} points, not {len(pts)}")
        if not np.isfinite(pts).all():
            raise BadInputError(f"{image}: a {kind}'s points must be finite numbers, got {pts.tolist()}")
        cells = [image, *(_number(x) for x in pts.ravel())]
        if with_bonds and kind == FIBER:
            cells += ["", ""]
        w.writerow(cells)
    return buffer.getvalue()
