"""Where a fiber broke in a tensile test, from the images after it (issue 17).

After the break S carries its piece away from N's (the protocol pulls it clear) and both jaws lower
the pieces back onto the glass.  Along the fiber as reconstructed before the test, from N's grasp point
to S's, each point is looked for twice in the view after: where it was (N's piece stays) and moved by S's
displacement (S's piece went with it), each against its brightness in the view before the test.  N's
piece covers the path up to the break, S's from there: the break is the split point that explains the
most of what is seen.  Its distance from the nearer jaw's inner edge says whether the fiber broke at
the jaw.

Each piece shows a little beyond its broken end (the optics' blur, the brightness looked up within a
couple of pixels, a fiber's end as wide as the fiber), so near the break both pieces are seen at once;
or the pieces leave a gap (a fragment lost, ends recoiled) where neither is.  Every split within that
stretch explains the views equally well: the break is taken at its middle (its first split would put
it about half a fiber's width towards N's jaw, its last as far towards S's), and the stretch's length
is kept (``ambiguous_um``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.errors import BadInputError

STEP_UM = 4.0  # the path sampled this often
MIN_SEEN = 0.6  # the split must explain at least this share of the path


@dataclass(frozen=True)
class BreakLocation:
    arc_from_n_um: float  # where along the fiber from N's grasp point
    span_arc_um: float  # N's grasp point to S's, along the fiber
    distance_from_jaw_um: float  # from the nearer jaw's inner edge
    explained: float  # the share of the path the split explains
    n_piece: float  # share of N's side seen where it was
    s_piece: float  # share of S's side seen moved with S
    ambiguous_um: float = 0.0  # the stretch of the path over which every split explains the views equally

    def to_dict(self) -> dict:
        return {k: round(float(v), 3) for k, v in self.__dict__.items()}


def path_between(line_um: np.ndarray, a_um, b_um, step_um: float = STEP_UM) -> tuple[np.ndarray, np.ndarray]:
    """The fiber's centerline from the point nearest ``a_um`` to the point nearest ``b_um``, resampled every
    ``step_um``: (points (M, 3), arc length from a (M,))."""
    line = np.asarray(line_um, dtype=float)
    ia = int(np.argmin(np.linalg.norm(line - np.asarray(a_um, dtype=float)[:3], axis=1)))
    ib = int(np.argmin(np.linalg.norm(line - np.asarray(b_um, dtype=float)[:3], axis=1)))
    part = line[ia:ib + 1] if ia <= ib else line[ib:ia + 1][::-1]
    if len(part) < 2:
        raise BadInputError("the grasp points lie at the same place of the fiber: no span to look along")
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(part, axis=0), axis=1))])
    s = np.arange(0.0, arc[-1] + 1e-9, step_um)
    pts = np.column_stack([np.interp(s, arc, part[:, k]) for k in range(3)])
    return pts, s


def _brightness(image: np.ndarray, px: np.ndarray, radius_px: int = 2) -> np.ndarray:
    h, w = image.shape
    k = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    bright = cv2.dilate(image, k)
    uv = np.round(px).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    out = np.full(len(uv), np.nan)
    out[inside] = bright[uv[inside, 1], uv[inside, 0]]
    return out


def locate_break(before: np.ndarray, after: np.ndarray, path_px: np.ndarray, moved_px: np.ndarray,
                 arc_um: np.ndarray, jaw_um: float) -> BreakLocation:
    """The break along ``path_px`` (the fiber from N's grasp point to S's, in the view, before the test),
    ``moved_px`` the same points moved with S; ``arc_um`` their arc lengths from N's point."""
    background = float(np.median(before))
    fiber = _brightness(before, path_px)
    lit = fiber > background + 10.0  # where the fiber showed before (the rest says nothing)
    if lit.sum() < 5:
        raise BadInputError("the fiber does not show in the view before the test: the break cannot be located")
    half = (background + fiber) / 2
    stayed = _brightness(after, path_px) >= half
    went = _brightness(after, moved_px) >= half
    stayed &= lit
    went &= lit
    n = int(lit.sum())
    # score of splitting before point c: N's piece seen before it, S's from it on
    n_cum = np.concatenate([[0], np.cumsum(stayed)])
    s_cum = np.concatenate([[0], np.cumsum(went[::-1])])[::-1]
    score = n_cum + s_cum
    explained = float(score.max()) / n
    if explained < MIN_SEEN:
        raise BadInputError(f"the pieces after the break explain only {100 * explained:.0f}% of the fiber's path: "
                            "the break cannot be located from these images")
    first, last = _widest_run(score == score.max())
    arc = np.asarray(arc_um, dtype=float)
    # split c lies between points c - 1 and c (the path's ends for c = 0 and c = len)
    splits = (np.concatenate([arc[:1], arc]) + np.concatenate([arc, arc[-1:]])) / 2
    at = float((splits[first] + splits[last]) / 2)
    c = int(np.searchsorted(arc, at))  # N's piece: the points before the break, S's: from it on
    span = float(arc[-1])
    edge = jaw_um / 2
    distance = max(0.0, min(at - edge, span - edge - at))
    lit_n, lit_s = lit[:c], lit[c:]
    return BreakLocation(at, span, distance, explained,
                         float(stayed[:c].sum() / max(lit_n.sum(), 1)), float(went[c:].sum() / max(lit_s.sum(), 1)),
                         float(splits[last] - splits[first]))


def _widest_run(best: np.ndarray) -> tuple[int, int]:
    """The first and last index of the longest run of True in ``best`` (the first such run on a tie)."""
    edges = np.diff(np.concatenate([[0], best.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k])
