"""Compile every numba kernel up front, before the first cycle.

The kernels are ``@njit(cache=True)``: a machine whose compile cache is cold
(a fresh install, a new numba or a changed kernel) compiles each on its first
call, seconds in all.  :func:`warm_up_kernels` makes those first calls on tiny
inputs of the types a cycle passes (8- and 16-bit frames), through the kernels'
public callers, so the compilation happens at opening instead of inside a
cycle's steps (whose time limits do not count it either: see
:func:`fibrobot_core.automation.control.compile_s`).  On a warm cache it only
loads the compiled code, in a fraction of a second.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import cv2
import numpy as np
from numba.core.event import install_recorder

from fibrobot_core.analysis.image import analyze_image
from fibrobot_core.grasp.params import WetGraspParams
from fibrobot_core.grasp.wet import choose_pair
from fibrobot_core.stereo.epipolar_match import match_epipolar
from fibrobot_core.vision.pruning import end_and_branch_points, prune
from fibrobot_core.vision.thinning import thin


class WarmUp(NamedTuple):
    seconds: float  # wall time of the warm-up
    compiled: int  # Fibrobot's kernels compiled, one per signature (0: all loaded from the cache, or compiled before)


def _drawn_frame() -> np.ndarray:
    """A small backlit frame: a straight fiber, and two crossing fibers (a bond) whose
    skeleton has four ends and a branch point."""
    img = np.full((120, 200), 10, np.uint8)
    cv2.line(img, (15, 20), (185, 24), 160, 5)
    cv2.line(img, (20, 60), (180, 110), 160, 5)
    cv2.line(img, (40, 110), (170, 55), 120, 5)
    return cv2.GaussianBlur(img, (0, 0), 1.0)


def _run_kernels() -> None:

    img8 = _drawn_frame()
    # the whole analysis as the cameras' frames meet it (correction, defects, segmentation with its
    # thinning and pruning, skeletons, sub-pixel measures): Mono8, and Mono12 as the realistic
    # simulated cameras and a real Mono12 camera deliver it (0..4095 in uint16)
    analyze_image(img8, um_per_px=2.0)
    analyze_image(img8.astype(np.uint16) * 16, um_per_px=2.0, significant_bits=12)
    skeleton = prune(thin(img8 > 80), 10)
    end_and_branch_points(skeleton)
    # the grasp-pair search along a straight 2 mm path
    s = np.linspace(0.0, 2000.0, 201)
    choose_pair(np.column_stack([s, np.zeros_like(s)]), s, WetGraspParams(), lambda _point: 1000.0)
    # the epipolar match of a short curve seen by two cameras side by side
    K = np.array([[1000.0, 0, 100], [0, 1000.0, 60], [0, 0, 1]])
    P1 = K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = K @ np.hstack([np.eye(3), np.array([[-50.0], [0.0], [0.0]])])
    xyz = np.column_stack([np.linspace(-20, 20, 30), np.linspace(-5, 5, 30), np.full(30, 1000.0), np.ones(30)])
    views = [(P @ xyz.T).T for P in (P1, P2)]
    match_epipolar(P1, P2, *(v[:, :2] / v[:, 2:] for v in views))


def warm_up_kernels() -> WarmUp:
    """Compile (or load from the cache) every numba kernel; the seconds it took and
    how many kernel specializations it compiled."""

    t0 = time.perf_counter()
    with install_recorder("numba:compile") as recorder:
        _run_kernels()
    return WarmUp(time.perf_counter() - t0, len(compiled_kernels(recorder.buffer)))


def compiled_kernels(buffer) -> set[tuple[str, tuple]]:
    """(kernel, argument types) of the Fibrobot kernels compiled, from the buffer of a
    ``numba.core.event.install_recorder("numba:compile")`` (numba's own jitted helpers left out)."""
    out = set()
    for _t, event in buffer:
        func = event.data["dispatcher"].py_func
        if event.is_start and func.__module__.startswith("fibrobot_core."):
            out.add((f"{func.__module__}.{func.__qualname__}", tuple(str(a) for a in event.data["args"])))
    return out
