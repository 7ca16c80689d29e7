"""Numba kernels for the OctoMap bit streams. Arrays and scalars only; wrapped by ``octree.io``.

Error codes returned by the decoders (0 = success) are translated into ``MapFormatError`` by the
caller, which knows the file name.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TREE_DEPTH = 16

OK = 0
ERR_TRUNCATED = 1
ERR_TOO_DEEP = 2
ERR_EMPTY_INNER = 3
ERR_BAD_VALUE = 4
ERR_TOO_MANY = 5


@njit(cache=True)
def decode_bt(buf, pos, keys, depths, values, log_free, log_occupied):  # pragma: no cover
    """Walk a ``.bt`` stream (depth first, 2 bytes per inner node, 2 bits per child).

    Child ``i`` of a node with key ``k`` and depth ``d`` has key ``k + offset(i) * 2**(15 - d)``
    with ``offset(i) = (i & 1, (i >> 1) & 1, (i >> 2) & 1)``. Bits ``2i, 2i+1`` of the
    little-endian 16-bit word are ``10`` for a free leaf, ``01`` for an occupied leaf, ``11`` for
    an inner node (bit 2i first, as OctoMap's ``std::bitset`` reads them).

    Each node's leaf children are written at once, branch-free; its inner children go on a stack in
    reverse so that the lowest index is read next, as the stream demands. Leaves therefore come out
    grouped by parent, not in strict pre-order. The output arrays need 8 spare rows beyond the
    leaves they may receive (their length minus 8 is the capacity).

    Leaves get ``log_free`` or ``log_occupied`` as their log-odds (OctoMap's clamping bounds).
    Returns ``(error, end_pos, n_leaves, n_nodes)``; on error ``end_pos`` is the offending offset.
    """
    n = buf.shape[0]
    cap = keys.shape[0] - 8
    stack = 8 * (TREE_DEPTH + 1)
    sx = np.zeros(stack, np.int64)
    sy = np.zeros(stack, np.int64)
    sz = np.zeros(stack, np.int64)
    sd = np.zeros(stack, np.int64)
    sp = 1
    n_leaves = 0
    n_nodes = 1
    while sp > 0:
        sp -= 1
        x = sx[sp]
        y = sy[sp]
        z = sz[sp]
        child_depth = sd[sp] + 1
        if pos + 2 > n:
            return ERR_TRUNCATED, pos, n_leaves, n_nodes
        bits = np.int64(buf[pos]) | (np.int64(buf[pos + 1]) << 8)
        if bits == 0:
            return ERR_EMPTY_INNER, pos, n_leaves, n_nodes
        if n_leaves > cap:
            return ERR_TOO_MANY, pos, n_leaves, n_nodes
        pos += 2
        size = np.int64(1) << (TREE_DEPTH - child_depth)
        for i in range(8):
            code = (bits >> (2 * i)) & 3
            keys[n_leaves, 0] = x + (i & 1) * size
            keys[n_leaves, 1] = y + ((i >> 1) & 1) * size
            keys[n_leaves, 2] = z + ((i >> 2) & 1) * size
            depths[n_leaves] = child_depth
            values[n_leaves] = log_occupied if code == 2 else log_free
            n_leaves += (code == 1) | (code == 2)
        inner = 0
        for i in range(7, -1, -1):
            sx[sp] = x + (i & 1) * size
            sy[sp] = y + ((i >> 1) & 1) * size
            sz[sp] = z + ((i >> 2) & 1) * size
            sd[sp] = child_depth
            is_inner = ((bits >> (2 * i)) & 3) == 3
            sp += is_inner
            inner += is_inner
        n_nodes += inner
        if inner and child_depth >= TREE_DEPTH:
            return ERR_TOO_DEEP, pos - 2, n_leaves, n_nodes
    if n_leaves > cap:
        return ERR_TOO_MANY, pos, n_leaves, n_nodes
    return OK, pos, n_leaves, n_nodes + n_leaves


@njit(cache=True)
def decode_ot(buf, pos, record, keys, depths, values, colors):  # pragma: no cover
    """Walk an ``.ot`` stream: per node a float32 value, an optional RGB triple, a child byte.

    ``record`` is 5 (OcTree) or 8 (ColorOcTree) bytes. Leaves are nodes whose child byte is 0; they
    come out in pre-order. Capacity is the length of the output arrays.
    Returns ``(error, end_pos, n_leaves, n_nodes)``.
    """
    cap = keys.shape[0]
    n = buf.shape[0]
    stack_key = np.zeros((TREE_DEPTH + 1, 3), np.int64)
    stack_bits = np.zeros(TREE_DEPTH + 1, np.int64)
    stack_next = np.zeros(TREE_DEPTH + 1, np.int64)
    fbuf = np.zeros(4, np.uint8)
    n_leaves = 0
    n_nodes = 0
    sp = 0
    depth = 0
    kx = np.int64(0)
    ky = np.int64(0)
    kz = np.int64(0)
    while True:
        # read the node at (kx, ky, kz, depth)
        if pos + record > n:
            return ERR_TRUNCATED, pos, n_leaves, n_nodes
        for b in range(4):
            fbuf[b] = buf[pos + b]
        value = fbuf.view(np.float32)[0]
        if not np.isfinite(value):
            return ERR_BAD_VALUE, pos, n_leaves, n_nodes
        child_bits = np.int64(buf[pos + record - 1])
        n_nodes += 1
        if child_bits == 0:
            if n_leaves >= cap:
                return ERR_TOO_MANY, pos, n_leaves, n_nodes
            keys[n_leaves, 0] = kx
            keys[n_leaves, 1] = ky
            keys[n_leaves, 2] = kz
            depths[n_leaves] = depth
            values[n_leaves] = value
            if record == 8:
                colors[n_leaves, 0] = buf[pos + 4]
                colors[n_leaves, 1] = buf[pos + 5]
                colors[n_leaves, 2] = buf[pos + 6]
            n_leaves += 1
        else:
            if depth >= TREE_DEPTH:
                return ERR_TOO_DEEP, pos, n_leaves, n_nodes
            stack_key[sp, 0] = kx
            stack_key[sp, 1] = ky
            stack_key[sp, 2] = kz
            stack_bits[sp] = child_bits
            stack_next[sp] = 0
            sp += 1
        pos += record
        # find the next node to read: the next existing child of the deepest open node
        found = False
        while sp > 0 and not found:
            top = sp - 1
            i = stack_next[top]
            while i < 8 and ((stack_bits[top] >> i) & 1) == 0:
                i += 1
            if i == 8:
                sp -= 1
                continue
            stack_next[top] = i + 1
            depth = top + 1
            size = np.int64(1) << (TREE_DEPTH - depth)
            kx = stack_key[top, 0] + (i & 1) * size
            ky = stack_key[top, 1] + ((i >> 1) & 1) * size
            kz = stack_key[top, 2] + ((i >> 2) & 1) * size
            found = True
        if not found:
            return OK, pos, n_leaves, n_nodes


@njit(cache=True)
def key_bounds(keys, depths):  # pragma: no cover - compiled
    """Min corner and one-past-max corner keys over all leaves: two (3,) int64 arrays."""
    lo = np.full(3, 1 << 30, np.int64)
    hi = np.full(3, -1, np.int64)
    for i in range(keys.shape[0]):
        size = np.int64(1) << (TREE_DEPTH - np.int64(depths[i]))
        for a in range(3):
            k = np.int64(keys[i, a])
            if k < lo[a]:
                lo[a] = k
            if k + size > hi[a]:
                hi[a] = k + size
    return lo, hi
