"""Guo-Hall thinning (SPEC 3.2)."""

from __future__ import annotations

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision._thinning_kernel import thin_padded
from fibrobot_core.vision.neighbourhood import GUO_HALL_LUT_EVEN, GUO_HALL_LUT_ODD


def pad_binary(mask: np.ndarray) -> np.ndarray:
    """Copy a 2D mask into a uint8 0/1 array with a one-pixel zero frame."""
    out = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), dtype=np.uint8)
    out[1:-1, 1:-1] = mask if mask.dtype == np.bool_ else (mask != 0)
    return out


def thin(mask: np.ndarray) -> np.ndarray:
    """Thin a binary image to one-pixel-wide 8-connected curves.

    Parameters
    ----------
    mask : (M, N) array
        Foreground where non-zero.

    Returns
    -------
    (M, N) bool ndarray, pixel-identical to ``skimage.morphology.thin(mask)``.

    Examples
    --------
    >>> import numpy as np
    >>> square = np.zeros((7, 7), dtype=bool)
    >>> square[1:-1, 2:-2] = True
    >>> square[0, 1] = True
    >>> thin(square).view(np.uint8)
    array([[0, 1, 0, 0, 0, 0, 0],
           [0, 0, 1, 0, 0, 0, 0],
           [0, 0, 0, 1, 0, 0, 0],
           [0, 0, 0, 1, 0, 0, 0],
           [0, 0, 0, 1, 0, 0, 0],
           [0, 0, 0, 0, 0, 0, 0],
           [0, 0, 0, 0, 0, 0, 0]], dtype=uint8)
    """
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise BadInputError(f"thin() needs a 2D mask, got an array of shape {mask.shape}")
    padded = pad_binary(mask)
    thin_padded(padded, GUO_HALL_LUT_ODD, GUO_HALL_LUT_EVEN)
    return padded[1:-1, 1:-1].astype(bool)
