"""What the live views draw of a frame's 2D analysis, prepared off the UI
thread (numpy only): the outlines, the skeletons by class, end and branch
points and the rule that set an object aside, each layer merged into one
array so the view draws it with one item.

Each overlay carries the :class:`ImageKey` of the image it was computed on;
a camera view draws an overlay only on that image (a late one, computed on
frames from before the zoom changed, the live analysis stopped, offline
images were opened or a wizard closed, is dropped)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.analysis.overlay import outline_px
from fibrobot_gui.palette import rgb

MAX_NOTES = 40  # text items cost the UI thread: the rest are in the log of a Detect


@dataclass(frozen=True)
class ImageKey:
    """What the views show: the live frames or offline images, and the session's view epoch, which
    the window moves on whenever what the frames show changes (the zoom, the sample, the live
    analysis switched off, a wizard closed, live and offline swapped)."""

    source: str = "live"  # "live" or "offline"
    epoch: int = 0


@dataclass
class ViewOverlay:
    key: ImageKey | None = None  # the image it was computed on (None: whatever is shown, e.g. cleared)
    skeletons: list[tuple[np.ndarray, tuple]] = field(default_factory=list)  # (u, v) points, colour
    outlines: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))  # NaN-separated polylines
    ends: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    branches: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    notes: list[tuple[float, float, str]] = field(default_factory=list)  # u, v, why set aside


def object_class(obj) -> str:
    """The meaning its skeleton is drawn in (:data:`fibrobot_gui.palette.CLASSES`): green only when
    the 2D rules decided it graspable (the wet mode's top view); a stereo rig's 2D analysis finds
    fibers without judging them ("fiber"); a fiber whose decision is within a rule's measurement noise
    is "borderline" (graspable only with ``allow_borderline``); what is not a target is "set aside"."""
    if getattr(getattr(obj, "wet_grasp", None), "borderline", False):
        return "borderline"
    if rejection_note(obj) is not None:
        return "set aside"
    if obj.object_class == "bond":
        return "bond"
    grasp = getattr(obj, "wet_grasp", None)
    return "fiber" if grasp is None else "graspable"


def object_colour(obj) -> tuple:
    return rgb(object_class(obj))


def rejection_note(obj) -> str | None:
    """Why the object is not a target, in a few words (None: it is one)."""
    grasp = getattr(obj, "wet_grasp", None)
    if grasp is not None and not grasp.graspable:
        if grasp.failed_rule == "borderline":
            return f"{obj.id}: borderline ({grasp.borderline_rule})"
        return f"{obj.id}: {grasp.failed_rule}"
    if obj.object_class not in ("fiber", "bond"):
        return f"{obj.id}: {obj.reason or obj.object_class}"
    if obj.touches_border:
        return f"{obj.id}: cut by the border"
    return None


def skeleton_segments(skeleton: np.ndarray, u0: int, v0: int) -> np.ndarray:
    """A skeleton image as line segments between 8-adjacent pixels, NaN-separated, in frame (u, v)."""
    sk = np.asarray(skeleton, dtype=bool)
    h, w = sk.shape
    out = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = sk[: h - dr, max(0, -dc): w - max(0, dc)]
        b = sk[dr:, max(0, dc): w - max(0, -dc) if dc < 0 else w]
        b = b[:, : a.shape[1]]
        r, c = np.nonzero(a & b)
        c = c + max(0, -dc)
        n = len(r)
        seg = np.full((n, 3, 2), np.nan)
        seg[:, 0, 0], seg[:, 0, 1] = c + u0, r + v0
        seg[:, 1, 0], seg[:, 1, 1] = c + dc + u0, r + dr + v0
        out.append(seg.reshape(-1, 2))
    return np.vstack(out) if out else np.empty((0, 2))


def live_overlay(result, key: ImageKey | None = None) -> ViewOverlay:
    ov = ViewOverlay(key=key)
    outlines, ends, branches = [], [], []
    for o in result.objects:
        colour = object_colour(o)
        if len(o.path_px):
            ov.skeletons.append((np.asarray(o.path_px, dtype=float), colour))
        else:  # a network: no single path; every pair of adjacent skeleton pixels joined
            ov.skeletons.append((skeleton_segments(o.skeleton, o.bbox_px[0], o.bbox_px[1]), colour))
        outlines.append(outline_px(o))
        ends.append(np.asarray(o.end_points_px, dtype=float).reshape(-1, 2))
        branches.append(np.asarray(o.branch_points_px, dtype=float).reshape(-1, 2))
        note = rejection_note(o)
        if note and len(ov.notes) < MAX_NOTES:
            ov.notes.append((float(o.bbox_px[0]), float(o.bbox_px[1]), note))
    if outlines:
        ov.outlines = np.vstack(outlines)
        ov.ends = np.vstack(ends)
        ov.branches = np.vstack(branches)
    return ov


def centerlines_of(detection) -> list[tuple[np.ndarray, float, str]]:
    """(centerline µm, width µm, kind) of each candidate and each bond's second fiber."""
    out = []
    for c in detection.candidates:
        out.append((c.centerline_um, c.width_um, c.kind))
        if c.secondary_um is not None:
            out.append((c.secondary_um, c.width_um, "bond"))
    return out
