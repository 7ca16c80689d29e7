"""Numba kernel of the survey's change grid (wrapped by ``survey.evidence``); arrays and scalars.

Why not ``grid._kernels.integrate_scans`` (measured on ``thesis_box.yaml``): a cell is 5 cm and
an object's face crosses it somewhere; exact traversal (Amanatides & Woo) clears every cell whose
*free part* a beam crosses. Once a face leaves the laser's view, the beams still passing through
the free part of its cells (grazing beams ending further along the face, beams passing a corner)
clear them: the thesis box lost its whole trailing face that way, and with it the raw end points
the measurement needs. (Speed is no reason either way: on 180 s of ``warehouse.yaml`` LMS100
data the traversal alone takes 4.3 s of CPU, this whole kernel about the same.)

A miss only matters where there is evidence (every other cell stays at the prior, see
``EvidenceConfig``), so this kernel turns the loop around, as the inverse sensor model of Thrun,
Burgard & Fox (*Probabilistic Robotics*, Table 9.2) does over the perceptual field: for each cell
with evidence it tests the beams within the angular extent of its *evidence point*, the mean of its
recent end points (sub-cell: where the surface was seen), and, where the cell's surface direction
is consistent, of the surface element through it. A beam is a miss for the cell if it *crosses*
that element (at a real angle: a beam running alongside a face does not clear it) or, without a
direction, passes close to the point, and ends behind it: it saw through where the evidence was.
The cost per scan is O(beams + evidence cells), not O(beams x range).
``tests/survey/test_kernels.py`` checks the kernel against a slow reference that tests every beam
against every cell.

Evidence lives in *slots*; a cell with evidence has one (``slot_of``), others hold -1. Per slot:
its cell, log-odds (float32, OctoMap's arithmetic), the counter of the last scan that moved it
(each cell moves at most once per scan, a hit winning over a miss), the times of its first hit,
its last hit and the start of its current *run* (occupied, hits no further apart than a gap), a
ring of its most recent raw end points with their sum and mean, and its surface direction.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FIRST_HIT, LAST_HIT, RUN_START = 0, 1, 2  # columns of ``times``
FREE, COUNTER, HIGH = 0, 1, 2  # entries of ``state``
# entries of ``params``
RMIN, RMAX, CLEAR, X0, Y0, RES, BASELINE = 0, 1, 2, 3, 4, 5, 6
RADIUS, BEHIND, SIN_MIN, CONSISTENCY, RATE, GAP = 7, 8, 9, 10, 11, 12
TWO_PI = 2.0 * math.pi


@njit(cache=True, error_model="numpy")
def _ends(ranges, pose, dirs, params, ex, ey, reach):  # pragma: no cover - compiled
    """End points (map frame) and clearing reach of one scan's beams; NaN end for non-returns."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rmin, rmax, clear = params[RMIN], params[RMAX], params[CLEAR]
    for j in range(ranges.shape[0]):
        r = ranges[j]
        if rmin <= r < rmax:
            ux = c * dirs[j, 0] - s * dirs[j, 1]
            uy = s * dirs[j, 0] + c * dirs[j, 1]
            ex[j], ey[j], reach[j] = pose[0] + r * ux, pose[1] + r * uy, r
        else:
            ex[j], ey[j] = np.nan, np.nan
            reach[j] = clear if r >= rmax else -1.0


@njit(cache=True, error_model="numpy")
def _candidates(ex, ey, excluded, width, height, params, cand):  # pragma: no cover - compiled
    """Flat cell of each return whose end point is a candidate, else -1; returns the count."""
    x0, y0, res = params[X0], params[Y0], params[RES]
    count = 0
    for j in range(ex.shape[0]):
        cand[j] = -1
        if ex[j] != ex[j]:
            continue
        col = math.floor((ex[j] - x0) / res)
        row = math.floor((ey[j] - y0) / res)
        if 0 <= col < width and 0 <= row < height:
            idx = row * width + col
            if not excluded[idx]:
                cand[j] = idx
                count += 1
    return count


@njit(cache=True, error_model="numpy")
def axial_at(ex, ey, j, spacing, baseline):  # pragma: no cover - compiled
    """Axial vector ``(cos 2 phi, sin 2 phi)`` of the surface direction at beam ``j``: the chord
    between the end points ``k`` beams either side, ``k = max(3, ceil(baseline / spacing))``;
    (0, 0) where a side has no return or lies more than ``6 k spacing`` away (a depth jump)."""
    k = max(3, math.ceil(baseline / spacing))
    n = ex.shape[0]
    if j - k < 0 or j + k >= n:
        return 0.0, 0.0
    ax, ay, bx, by = ex[j - k], ey[j - k], ex[j + k], ey[j + k]
    limit = 6.0 * k * spacing
    if not (math.hypot(ax - ex[j], ay - ey[j]) < limit):  # also False for NaN
        return 0.0, 0.0
    if not (math.hypot(bx - ex[j], by - ey[j]) < limit):
        return 0.0, 0.0
    tx, ty = bx - ax, by - ay
    norm = tx * tx + ty * ty
    if norm <= 0.0:
        return 0.0, 0.0
    return (tx * tx - ty * ty) / norm, 2.0 * tx * ty / norm


@njit(cache=True, error_model="numpy", inline="always")
def fast_atan2(y, x):  # pragma: no cover - compiled
    """``atan2(y, x)`` within 2e-5 rad (a polynomial for atan on [0, 1]); for beam culling
    only, which adds a beam of slack."""
    ax, ay = abs(x), abs(y)
    big = max(ax, ay)
    if big == 0.0:
        return 0.0
    a = min(ax, ay) / big
    q = a * a
    r = a * (0.9998660 + q * (-0.3302995 + q * (0.1801410 + q * (-0.0851330 + q * 0.0208351))))
    if ay > ax:
        r = 0.5 * math.pi - r
    if x < 0.0:
        r = math.pi - r
    return -r if y < 0.0 else r


@njit(cache=True, error_model="numpy")
def element(tangent, consistency):  # pragma: no cover - compiled
    """``(surface, tx, ty)``: whether the axial mean ``tangent`` is consistent (resultant >=
    ``consistency``), and the unit surface direction."""
    phi = 0.5 * math.atan2(tangent[1], tangent[0])
    surface = math.hypot(tangent[0], tangent[1]) >= consistency
    return surface, math.cos(phi), math.sin(phi)


@njit(cache=True, error_model="numpy")
def saw_through(mx, my, surface, tx, ty, ox, oy, ux, uy, reach, params):  # pragma: no cover
    """True if the beam ``o + t u`` (unit ``u``, reaching ``reach`` metres) saw through the
    evidence at ``(mx, my)`` whose surface direction is ``(tx, ty)`` (``element``).

    With a consistent direction (``surface``) the evidence is a surface element of half-length
    RADIUS: the beam must cross it at more than ``asin(SIN_MIN)`` and end BEHIND or more behind
    it along the element's normal (so beams running alongside a face, or ending on it just behind
    an end point that noise put in front, never clear it). Without a direction the evidence is a
    point: the beam must pass within RADIUS of it and reach BEHIND beyond it.
    """
    radius, behind = params[RADIUS], params[BEHIND]
    dx, dy = mx - ox, my - oy
    if surface:
        across = ux * ty - uy * tx  # -(u . normal), normal = (-ty, tx)
        if abs(across) < params[SIN_MIN]:
            return False
        along = (dx * ty - dy * tx) / across  # distance along the beam to the element's line
        offset = (along * ux - dx) * tx + (along * uy - dy) * ty
        return along > 0.0 and abs(offset) < radius and (reach - along) * abs(across) >= behind
    along = dx * ux + dy * uy
    return along > 0.0 and abs(dx * uy - dy * ux) < radius and reach >= along + behind


@njit(cache=True, error_model="numpy")
def _missed(mx, my, tangent, pose, c, s, reach, dirs, first, inc, period, max_reach, params):
    """True if a beam of the scan saw through the evidence. Tests only the beams within the
    evidence's angular extent that reach at least ``dist - RADIUS + BEHIND`` (what every test
    of ``saw_through`` needs): a superset of those it can accept."""  # pragma: no cover
    radius, behind = params[RADIUS], params[BEHIND]
    dx, dy = mx - pose[0], my - pose[1]
    dist = math.sqrt(dx * dx + dy * dy)
    if dist <= radius:
        return True  # the laser stands where the evidence was
    need = dist - radius + behind
    if need > max_reach:
        return False
    x = radius / dist
    half = (1.05 * x if x < 0.5 else 0.5 * math.pi) + inc  # >= asin(x), one beam of slack
    lo = fast_atan2(dy, dx) - pose[2] - first - half
    lo -= TWO_PI * math.floor(lo / TWO_PI)  # into [0, 2 pi)
    n = reach.shape[0]
    shaped = False
    surface, tx, ty = False, 0.0, 0.0
    for j in range(math.ceil(lo / inc), math.floor((lo + 2.0 * half) / inc) + 1):
        jj = j if j < n else j - period
        if jj < 0 or jj >= n or reach[jj] < need:
            continue  # no such beam, or it ends before getting behind the evidence
        if not shaped:
            surface, tx, ty = element(tangent, params[CONSISTENCY])
            shaped = True
        ux = c * dirs[jj, 0] - s * dirs[jj, 1]
        uy = s * dirs[jj, 0] + c * dirs[jj, 1]
        if saw_through(mx, my, surface, tx, ty, pose[0], pose[1], ux, uy, reach[jj], params):
            return True
    return False


@njit(cache=True, error_model="numpy")
def integrate(
    slot_of,
    excluded,
    width,
    height,
    cell_of,
    log_odds,
    stamp,
    times,
    count,
    points,
    sums,
    mean,
    tangent,
    free,
    state,
    ranges,
    poses,
    stamps,
    dirs,
    first,
    inc,
    period,
    params,
    model,
):  # pragma: no cover - compiled
    """Integrate scans into the slots in place.

    Args:
        slot_of: (H * W,) int32 slot of each cell, -1 without evidence.
        excluded: (H * W,) bool, True where an end point is no candidate (the reference).
        width, height: W, H cells.
        cell_of: (S,) int64 flat cell of each slot, -1 for a free slot.
        log_odds: (S,) float32. stamp: (S,) int64 counter of the last scan that moved the slot.
        times: (S, 3) float64 first hit, last hit, start of the current run (occupied with no gap
            between hits longer than GAP; NaN while not occupied), seconds.
        count: (S,) int64 end points written (the ring position is ``count % K``).
        points: (S, K, 4) float32 end point x, y and laser x, y, metres, map frame.
        sums, mean: (S, 2) float64 sum and mean of the end points in the ring (the mean is the
            cell's evidence point).
        tangent: (S, 2) float64 running mean of the surface direction's axial vector; each new
            sample moves it RATE of the way.
        free: (S,) int64 stack of free slots, its first ``state[FREE]`` entries valid.
        state: (3,) int64 free count, scan counter, high-water mark of used slots.
        ranges: (M, N) float32 metres, REP 117, beams in increasing angle order.
        poses: (M, 3) laser poses, map frame. stamps: (M,) seconds.
        dirs: (N, 2) cos, sin of the beam angles in the laser frame.
        first, inc: angle of beam 0 and the increment (> 0), radians.
        period: beams per full turn, ``round(2 pi / inc)``.
        params: (13,) float64, see the constants above: range limits and the max-range beams'
            clearing reach (-1: none), grid corner and resolution, tangent baseline, miss test.
        model: (6,) float32 log-odds hit, miss, clamp min, clamp max, occupied, forget.

    Returns:
        ``(scans, candidates)``: scans integrated (fewer than M when a scan has more candidates
        than free slots: grow the slot arrays and call again with the rest) and their candidate
        end points.
    """
    n = ranges.shape[1]
    ex, ey, reach = np.empty(n), np.empty(n), np.empty(n)
    cand = np.empty(n, np.int64)
    total = 0
    for s in range(poses.shape[0]):
        _ends(ranges[s], poses[s], dirs, params, ex, ey, reach)
        found = _candidates(ex, ey, excluded, width, height, params, cand)
        if state[FREE] < found:
            return s, total
        total += found
        state[COUNTER] += 1
        _hits(
            slot_of,
            cell_of,
            log_odds,
            stamp,
            times,
            count,
            points,
            sums,
            mean,
            tangent,
            free,
            state,
            ex,
            ey,
            reach,
            cand,
            poses[s],
            stamps[s],
            inc,
            params,
            model,
        )
        _misses(
            slot_of,
            cell_of,
            log_odds,
            stamp,
            times,
            count,
            mean,
            tangent,
            free,
            state,
            reach,
            poses[s],
            stamps[s],
            dirs,
            first,
            inc,
            period,
            params,
            model,
        )
    return poses.shape[0], total


@njit(cache=True, error_model="numpy")
def _hits(
    slot_of,
    cell_of,
    log_odds,
    stamp,
    times,
    count,
    points,
    sums,
    mean,
    tangent,
    free,
    state,
    ex,
    ey,
    reach,
    cand,
    pose,
    t,
    inc,
    params,
    model,
):  # pragma: no cover - compiled
    """Candidate end points: hits (once per cell and scan), ring, evidence point, direction."""
    hit, hi, occ = model[0], model[3], model[4]
    counter, ring = state[COUNTER], points.shape[1]
    rate, gap, baseline = params[RATE], params[GAP], params[BASELINE]
    for j in range(cand.shape[0]):
        idx = cand[j]
        if idx < 0:
            continue
        sl = slot_of[idx]
        if sl < 0:
            state[FREE] -= 1
            sl = free[state[FREE]]
            slot_of[idx], cell_of[sl] = sl, idx
            log_odds[sl], stamp[sl], count[sl] = 0.0, -1, 0
            sums[sl, 0], sums[sl, 1], tangent[sl, 0], tangent[sl, 1] = 0.0, 0.0, 0.0, 0.0
            times[sl, FIRST_HIT], times[sl, LAST_HIT], times[sl, RUN_START] = t, t, np.nan
            state[HIGH] = max(state[HIGH], sl + 1)
        if stamp[sl] != counter:
            stamp[sl] = counter
            old = log_odds[sl]
            new = min(old + hit, hi)
            log_odds[sl] = new
            if old < occ <= new or (new >= occ and t - times[sl, LAST_HIT] > gap):
                times[sl, RUN_START] = t  # occupied from now, or again after a gap
        times[sl, LAST_HIT] = t
        pos = count[sl] % ring
        if count[sl] >= ring:
            sums[sl, 0] -= points[sl, pos, 0]
            sums[sl, 1] -= points[sl, pos, 1]
        x, y = np.float32(ex[j]), np.float32(ey[j])
        points[sl, pos, 0], points[sl, pos, 1] = x, y
        points[sl, pos, 2], points[sl, pos, 3] = pose[0], pose[1]
        sums[sl, 0] += x
        sums[sl, 1] += y
        count[sl] += 1
        kept = min(count[sl], ring)
        mean[sl, 0], mean[sl, 1] = sums[sl, 0] / kept, sums[sl, 1] / kept
        a0, a1 = axial_at(ex, ey, j, reach[j] * inc, baseline)
        if a0 != 0.0 or a1 != 0.0:
            tangent[sl, 0] += rate * (a0 - tangent[sl, 0])
            tangent[sl, 1] += rate * (a1 - tangent[sl, 1])


@njit(cache=True, error_model="numpy")
def _misses(
    slot_of,
    cell_of,
    log_odds,
    stamp,
    times,
    count,
    mean,
    tangent,
    free,
    state,
    reach,
    pose,
    t,
    dirs,
    first,
    inc,
    period,
    params,
    model,
):  # pragma: no cover - compiled
    """Misses for every slot not hit in this scan whose evidence a beam saw through."""
    miss, lo, occ, forget = model[1], model[2], model[4], model[5]
    counter = state[COUNTER]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    max_reach = reach.max()
    for sl in range(state[HIGH]):
        cell = cell_of[sl]
        if cell < 0 or stamp[sl] == counter:
            continue
        if not _missed(
            mean[sl, 0],
            mean[sl, 1],
            tangent[sl],
            pose,
            c,
            s,
            reach,
            dirs,
            first,
            inc,
            period,
            max_reach,
            params,
        ):
            continue
        old = log_odds[sl]
        new = max(old + miss, lo)
        log_odds[sl], stamp[sl] = new, counter
        if old >= occ > new:
            times[sl, RUN_START] = np.nan
        if new < forget:
            slot_of[cell], cell_of[sl] = -1, -1
            count[sl] = 0
            free[state[FREE]] = sl
            state[FREE] += 1
