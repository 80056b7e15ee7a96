"""Spur pruning (SPEC 3.3, Niemistö et al. 2005) and end/branch points."""

from __future__ import annotations

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision._skeleton_kernels import classify_pixels, prune_padded
from fibrobot_core.vision.neighbourhood import IS_BRANCH_POINT, IS_END_POINT
from fibrobot_core.vision.thinning import pad_binary


def prune_padded_inplace(padded: np.ndarray, max_spur_px: int) -> None:
    """Prune a padded uint8 skeleton (see :func:`pad_binary`) in place."""
    if max_spur_px > 1:
        prune_padded(padded, int(max_spur_px), IS_END_POINT, IS_BRANCH_POINT)


def prune(skeleton: np.ndarray, max_spur_px: int) -> np.ndarray:
    """Remove spurs of up to ``max_spur_px`` pixels from a one-pixel skeleton.

    Parameters
    ----------
    skeleton : (M, N) array, foreground where non-zero (a thinned image).
    max_spur_px : the thesis's Np; components of at most Np - 1 pixels that end
        in an end point, once the branch points' 3x3 neighbourhoods are cut out,
        are spurs.  ``max_spur_px <= 1`` removes nothing.

    Returns
    -------
    (M, N) bool ndarray.  Iterates until the skeleton stops changing, so spurs
    on spurs go too; main branches keep their ends.
    """
    skeleton = np.asarray(skeleton)
    if skeleton.ndim != 2:
        raise BadInputError(f"prune() needs a 2D skeleton, got shape {skeleton.shape}")
    if int(max_spur_px) != max_spur_px or max_spur_px < 0:
        raise BadInputError(f"max_spur_px must be a whole number >= 0, got {max_spur_px!r}")
    padded = pad_binary(skeleton)
    prune_padded_inplace(padded, int(max_spur_px))
    return padded[1:-1, 1:-1].astype(bool)


def end_and_branch_points(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) arrays of shape (K, 2) of the end points and branch points.

    End point: the neighbours form one run and there are at most three (one
    neighbour on a clean curve); branch point: crossing number >= 3.
    """
    padded = pad_binary(np.asarray(skeleton))
    ends, branches = classify_pixels(padded, IS_END_POINT, IS_BRANCH_POINT)
    w = padded.shape[1]

    def rc(flat: np.ndarray) -> np.ndarray:
        return np.column_stack([flat // w - 1, flat % w - 1]).astype(np.int64)

    return rc(ends), rc(branches)
