"""Stage 2, the evidence: a probabilistic change grid over the base map's cells.

Candidates (``reference``) are hits; every beam that passes through a cell holding evidence is a
miss (``_kernels`` explains the exact beam-cell test); each cell moves at most once per scan, a hit
winning (OctoMap's ``insertPointCloud`` rule, Hornung et al. 2013, Sec. 3.1), by the log-odds
update of Eq. (2) with clamping (Eq. 3). A cell enters the grid at its first hit and is forgotten
when its probability falls below ``forget_below``; every other cell is at the prior, so free space
never has to be stored and the state is O(cells with evidence), whatever the map's size.

Besides its log-odds a cell keeps when it was first and last hit, its *dwell* (how long it has
been occupied with hits no more than ``dwell_gap`` apart: a person pacing back to the same spot,
or a forklift shuttling past, starts a new run at each visit), and a ring of its most recent raw
end points with the laser position each was seen from (for shape fitting and sides).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.scan.types import ScanGeometry
from mapyard.survey import _kernels as _k
from mapyard.survey.config import EvidenceConfig
from mapyard.survey.reference import Reference

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class CellEvidence:
    """The occupied cells of the change grid at one moment (one row per cell).

    Attributes:
        cells: (n,) int64 flat cell index ``row * W + col`` in the base map.
        centres: (n, 2) float64 cell centres, map frame, metres.
        log_odds: (n,) float32.
        first_hit, last_hit: (n,) float64 seconds.
        dwell: (n,) float64 seconds of the cell's current run: occupied, with no gap between
            hits longer than ``EvidenceConfig.dwell_gap`` (last hit - start of the run).
        slots: (n,) int64 slot of each cell (for ``ChangeGrid.points``).
    """

    cells: NDArray[np.int64]
    centres: F64
    log_odds: NDArray[np.float32]
    first_hit: F64
    last_hit: F64
    dwell: F64
    slots: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.cells)

    def subset(self, index: ArrayLike) -> CellEvidence:
        """The rows ``index`` (an index array or a boolean mask)."""
        i = np.asarray(index)
        return CellEvidence(
            self.cells[i],
            self.centres[i],
            self.log_odds[i],
            self.first_hit[i],
            self.last_hit[i],
            self.dwell[i],
            self.slots[i],
        )


class ChangeGrid:
    """The change grid of one survey (see the module docstring).

    Args:
        reference: the base map's explained cells; the grid has its cells.
        config: sensor model and storage settings.
        initial_slots: cells with evidence allocated up front (the arrays grow by doubling).
    """

    def __init__(
        self, reference: Reference, config: EvidenceConfig, *, initial_slots: int = 4096
    ) -> None:
        if not isinstance(reference, Reference):
            raise ParameterError(f"reference must be a Reference, got {type(reference)}")
        self.reference, self.config = reference, config
        h, w = reference.shape
        self._slot_of = np.full(h * w, -1, np.int32)
        self._model = np.array(config.log_odds, np.float32)
        self._test = np.array(config.miss_test, np.float64)
        self._state = np.array([0, 0, 0], np.int64)
        self._alloc(max(1, int(initial_slots)))
        self._beams: tuple[ScanGeometry, F64, float, float, int, NDArray[np.float64]] | None = None
        self._excluded = np.ascontiguousarray(reference.excluded.reshape(-1))
        self.num_scans = 0
        self.num_candidates = 0

    @classmethod
    def from_config(cls, config: EvidenceConfig, reference: Reference) -> ChangeGrid:
        """A change grid with the settings of ``config``."""
        return cls(reference, config)

    # --- storage -------------------------------------------------------------------------------
    def _alloc(self, capacity: int) -> None:
        k = self.config.points_per_cell
        self._cell_of = np.full(capacity, -1, np.int64)
        self._log_odds = np.zeros(capacity, np.float32)
        self._stamp = np.full(capacity, -1, np.int64)
        self._times = np.full((capacity, 3), np.nan)
        self._count = np.zeros(capacity, np.int64)
        self._points = np.zeros((capacity, k, 4), np.float32)
        self._sums = np.zeros((capacity, 2), np.float64)
        self._mean = np.zeros((capacity, 2), np.float64)
        self._tangent = np.zeros((capacity, 2), np.float64)
        self._free = np.arange(capacity - 1, -1, -1, dtype=np.int64)
        self._state[_k.FREE] = capacity

    def _grow(self, needed: int) -> None:
        """Room for at least ``needed`` more cells with evidence (amortised doubling)."""
        old = len(self._cell_of)
        new = max(2 * old, old + needed)
        arrays = self._per_slot()
        free, top = self._free, int(self._state[_k.FREE])
        points = self._points
        self._alloc(new)
        for mine, theirs in zip(self._per_slot(), arrays, strict=True):
            mine[:old] = theirs
        self._points[:old] = points
        added = np.arange(new - 1, old - 1, -1, dtype=np.int64)  # used after the old free ones
        self._free[: len(added)] = added
        self._free[len(added) : len(added) + top] = free[:top]
        self._state[_k.FREE] = len(added) + top

    def _per_slot(self) -> tuple[NDArray[np.generic], ...]:
        return (
            self._cell_of,
            self._log_odds,
            self._stamp,
            self._times,
            self._count,
            self._sums,
            self._mean,
            self._tangent,
        )

    @property
    def capacity(self) -> int:
        """Cells with evidence the arrays hold before they grow."""
        return len(self._cell_of)

    @property
    def evidence_cells(self) -> int:
        """Cells holding evidence now (occupied or not)."""
        return len(self._cell_of) - int(self._state[_k.FREE])

    # --- integration ---------------------------------------------------------------------------
    def _beam_layout(
        self, geometry: ScanGeometry
    ) -> tuple[F64, float, float, int, NDArray[np.float64]]:
        """Directions (N, 2) in increasing angle order, first angle, increment, beams per turn,
        and the kernel's parameters."""
        if self._beams is None or self._beams[0] != geometry:
            n, inc = geometry.num_beams, geometry.angle_increment
            first = geometry.angle_min if inc > 0 else geometry.angle_min + (n - 1) * inc
            angles = first + abs(inc) * np.arange(n)
            dirs = np.ascontiguousarray(np.stack([np.cos(angles), np.sin(angles)], axis=1))
            period = max(1, round(2.0 * math.pi / abs(inc)))
            cfg, ref = self.config, self.reference
            clear = geometry.range_max if cfg.clear_max_range else -1.0
            params = np.array(
                [
                    geometry.range_min,
                    geometry.range_max,
                    clear,
                    ref.origin[0],
                    ref.origin[1],
                    ref.resolution,
                    cfg.tangent_baseline,
                    *cfg.miss_test,
                ],
                np.float64,
            )
            self._beams = (geometry, dirs, float(first), float(abs(inc)), period, params)
        return self._beams[1:]

    def integrate(
        self, ranges: ArrayLike, geometry: ScanGeometry, laser_poses: ArrayLike, stamps: ArrayLike
    ) -> int:
        """Integrate M scans, in order.

        Args:
            ranges: (M, N) metres, REP 117 conventions, ``N = geometry.num_beams``.
            geometry: the beam layout (a negative increment is handled).
            laser_poses: (M, 3) x, y, yaw of the laser in the map frame, metres and radians.
            stamps: (M,) seconds, non-decreasing across calls.

        Returns:
            The number of candidate end points in these scans.

        Raises:
            ParameterError: on wrong shapes or non-finite poses or stamps.
        """
        r, poses, t = _checked(ranges, geometry, laser_poses, stamps)
        if len(r) == 0:
            return 0
        dirs, first, inc, period, params = self._beam_layout(geometry)
        if geometry.angle_increment < 0:
            r = np.ascontiguousarray(r[:, ::-1])
        done = candidates = 0
        while done < len(r):
            scans, found = _k.integrate(
                self._slot_of,
                self._excluded,
                self.reference.shape[1],
                self.reference.shape[0],
                self._cell_of,
                self._log_odds,
                self._stamp,
                self._times,
                self._count,
                self._points,
                self._sums,
                self._mean,
                self._tangent,
                self._free,
                self._state,
                r[done:],
                poses[done:],
                t[done:],
                dirs,
                first,
                inc,
                period,
                params,
                self._model,
            )
            done += int(scans)
            candidates += int(found)
            if done < len(r):
                self._grow(r.shape[1])
        self.num_scans += len(r)
        self.num_candidates += candidates
        return candidates

    # --- queries -------------------------------------------------------------------------------
    def occupied(self) -> CellEvidence:
        """The cells at or above the occupied threshold, in flat-cell order."""
        high = int(self._state[_k.HIGH])
        cell = self._cell_of[:high]
        lo = self._log_odds[:high]
        slots = np.flatnonzero((cell >= 0) & (lo >= self._model[4]))
        slots = slots[np.argsort(cell[slots], kind="stable")]
        flat = cell[slots]
        w, res = self.reference.shape[1], self.reference.resolution
        ox, oy = self.reference.origin
        centres = np.stack([ox + (flat % w + 0.5) * res, oy + (flat // w + 0.5) * res], axis=1)
        times = self._times[slots]
        return CellEvidence(
            flat,
            centres,
            lo[slots].copy(),
            times[:, _k.FIRST_HIT],
            times[:, _k.LAST_HIT],
            times[:, _k.LAST_HIT] - times[:, _k.RUN_START],
            slots,
        )

    def points(self, slots: ArrayLike) -> tuple[F64, F64, F64, NDArray[np.int64]]:
        """Raw end points kept for ``slots`` (the most recent ``points_per_cell`` of each cell).

        Returns:
            (P, 2) end points and (P, 2) laser positions they were seen from, map frame, metres;
            (P,) weights, the hits each kept point stands for (a cell's hits / its kept points,
            so weighted statistics follow all hits, not the ring's sample); (P,) index into
            ``slots`` of each point's cell.
        """
        sl = np.asarray(slots, dtype=np.int64).reshape(-1)
        k = self._points.shape[1]
        count = self._count[sl]
        n = np.minimum(count, k)
        mask = np.arange(k)[None, :] < n[:, None]
        owner = np.broadcast_to(np.arange(len(sl))[:, None], mask.shape)[mask]
        pts = self._points[sl][mask].astype(np.float64)
        weights = (count / np.maximum(n, 1))[owner].astype(np.float64)
        return pts[:, :2], pts[:, 2:], weights, owner

    def slots_of(self, cells: ArrayLike) -> NDArray[np.int64]:
        """Slots of the flat ``cells`` that hold evidence (cells without are skipped)."""
        sl = self._slot_of[np.asarray(cells, dtype=np.int64).reshape(-1)]
        return sl[sl >= 0].astype(np.int64)

    def log_odds_grid(self) -> NDArray[np.float32]:
        """(H, W) float32 log-odds of every cell (0 without evidence), row 0 = lowest y."""
        h, w = self.reference.shape
        out = np.zeros(h * w, np.float32)
        high = int(self._state[_k.HIGH])
        used = self._cell_of[:high] >= 0
        out[self._cell_of[:high][used]] = self._log_odds[:high][used]
        return out.reshape(h, w)


def _checked(
    ranges: ArrayLike, geometry: ScanGeometry, laser_poses: ArrayLike, stamps: ArrayLike
) -> tuple[NDArray[np.float32], F64, F64]:
    if not isinstance(geometry, ScanGeometry):
        raise ParameterError(f"geometry must be a ScanGeometry, got {type(geometry)}")
    r = np.ascontiguousarray(ranges, dtype=np.float32)
    if r.ndim != 2 or r.shape[1] != geometry.num_beams:
        raise ParameterError(f"ranges must be (M, {geometry.num_beams}), got shape {r.shape}")
    poses = np.ascontiguousarray(laser_poses, dtype=np.float64)
    t = np.ascontiguousarray(stamps, dtype=np.float64)
    if poses.shape != (len(r), 3) or not np.all(np.isfinite(poses)):
        raise ParameterError(f"laser_poses must be ({len(r)}, 3) finite, got {poses.shape}")
    if t.shape != (len(r),) or not np.all(np.isfinite(t)):
        raise ParameterError(f"stamps must be ({len(r)},) finite seconds, got {t.shape}")
    return r, poses, t
