"""Numba kernels of the extraction: one pass over all leaves, no temporaries.

Arrays and scalars only; wrapped by ``extraction.project``, tested against a slow reference.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TREE_DEPTH = 16


@njit(cache=True)
def paint_max(
    keys, depths, values, lo_x, lo_y, shift, u_lo, u_hi, slice_mode, best
):  # pragma: no cover
    """Per cell, the maximum log-odds of the leaves taking part; ``best`` starts at -inf.

    A leaf deeper than ``16 - shift`` is seen as its ancestor at that depth (OctoMap's leaf
    iterator with ``maxDepth``): the ancestor's vertical extent decides whether it takes part,
    and its value is the maximum of its descendants, which the maximum here yields.
    """
    for i in range(keys.shape[0]):
        size = np.int64(1) << (TREE_DEPTH - np.int64(depths[i]))
        kz = np.int64(keys[i, 2])
        if size < (np.int64(1) << shift):
            size = np.int64(1) << shift
            kz = (kz >> shift) << shift
        top = kz + size
        if slice_mode:
            if not (kz <= u_lo and top > u_lo):
                continue
        elif not (kz < u_hi and top > u_lo):
            continue
        c0 = (np.int64(keys[i, 0]) - lo_x) >> shift
        r0 = (np.int64(keys[i, 1]) - lo_y) >> shift
        v = values[i]
        span = size >> shift
        if span == 1:  # most leaves: one cell, no loop
            if v > best[r0, c0]:
                best[r0, c0] = v
            continue
        for r in range(r0, r0 + span):
            for c in range(c0, c0 + span):
                if v > best[r, c]:
                    best[r, c] = v
    return best
