"""Lookup tables over the 8-neighbourhood code of a pixel.

The code of a pixel is the sum of ``weight * neighbour`` with the weights of
``scikit-image``'s thinning (counter-clockwise from the right neighbour)::

    8   4   2          p1 p2 p3
    16  .   1    ==    p8 p  p4
    32  64 128         p7 p6 p5

so bit ``k`` of the code is the neighbour at ``NEIGHBOUR_OFFSETS[k]`` (row,
column).  SPEC 3.2 numbers the neighbours p1..p8 clockwise from the top-left;
``_spec_neighbours`` translates a code into that numbering so each table below
is written exactly as SPEC states it.
"""

from __future__ import annotations

import numpy as np

#: (d_row, d_col) of bit k of the neighbourhood code.
NEIGHBOUR_OFFSETS: tuple[tuple[int, int], ...] = (
    (0, 1),  # bit 0: right          p4
    (-1, 1),  # bit 1: top-right     p3
    (-1, 0),  # bit 2: top           p2
    (-1, -1),  # bit 3: top-left     p1
    (0, -1),  # bit 4: left          p8
    (1, -1),  # bit 5: bottom-left   p7
    (1, 0),  # bit 6: bottom         p6
    (1, 1),  # bit 7: bottom-right   p5
)

# SPEC index i (1..8) -> bit of the code
_SPEC_TO_BIT = {1: 3, 2: 2, 3: 1, 4: 0, 5: 7, 6: 6, 7: 5, 8: 4}


def _spec_neighbours(code: int) -> dict[int, bool]:
    return {i: bool(code >> bit & 1) for i, bit in _SPEC_TO_BIT.items()}


def _guo_hall_deletable(code: int, odd_subiteration: bool) -> bool:
    p = _spec_neighbours(code)

    def at(i: int) -> bool:  # 1-based, wraps mod 8
        return p[(i - 1) % 8 + 1]

    c = sum(1 for i in (2, 4, 6, 8) if (not at(i)) and (at(i + 1) or at(i + 2)))
    n1 = (p[1] or p[2]) + (p[3] or p[4]) + (p[5] or p[6]) + (p[7] or p[8])
    n2 = (p[2] or p[3]) + (p[4] or p[5]) + (p[6] or p[7]) + (p[8] or p[1])
    if c != 1 or not 2 <= min(n1, n2) <= 3:
        return False
    if odd_subiteration:
        return not ((p[2] or p[3] or not p[5]) and p[4])
    return not ((p[6] or p[7] or not p[1]) and p[8])


def _crossing_number(code: int) -> int:
    ring = [code >> k & 1 for k in range(8)]  # a closed walk around the pixel
    return sum(1 for k in range(8) if ring[k] == 0 and ring[(k + 1) % 8] == 1)


#: Guo-Hall deletion tables of the first (odd) and second (even) sub-iteration.
GUO_HALL_LUT_ODD = np.array([_guo_hall_deletable(n, True) for n in range(256)], dtype=np.uint8)
GUO_HALL_LUT_EVEN = np.array([_guo_hall_deletable(n, False) for n in range(256)], dtype=np.uint8)

#: Number of 0 -> 1 transitions walking once around the neighbours.
CROSSING_NUMBER = np.array([_crossing_number(n) for n in range(256)], dtype=np.uint8)

#: Number of set neighbours.
NEIGHBOUR_COUNT = np.array([bin(n).count("1") for n in range(256)], dtype=np.uint8)

#: End point: the neighbours form one run around the pixel (crossing number 1)
#: and there are at most three of them.  On a clean one-pixel curve this is the
#: pixel with exactly one neighbour; it also holds for a tip that turns a corner
#: (two touching neighbours) and for the stub that step 3 of pruning leaves
#: beside a branch point (three neighbours in a row), which SPEC 3.3's step 4 is
#: there to remove.
IS_END_POINT = ((CROSSING_NUMBER == 1) & (NEIGHBOUR_COUNT <= 3)).astype(np.uint8)

#: Branch point: crossing number 3 or more (SPEC 3.3), never neighbour count.
IS_BRANCH_POINT = (CROSSING_NUMBER >= 3).astype(np.uint8)
