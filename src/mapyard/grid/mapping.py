"""Occupancy grid mapping from 2D laser scans with known poses: OctoMap's sensor model in the plane.

Each scan is integrated as ``OccupancyOcTreeBase::insertPointCloud`` integrates a point cloud
(Hornung et al., "OctoMap", Autonomous Robots 34(3), 2013, Sec. 3.1, Eq. (2)-(3)), one cell layer
instead of voxels:

1. every cell a beam passes from the laser to its end point is *free*, the end cell excluded (an
   exact Amanatides-Woo grid traversal, ``_kernels``);
2. the end cell of every return (REP 117 RETURN) is *occupied*; max-range beams, and too-close or
   invalid ones where enabled, only clear, up to ``clear_max_range`` (capped at ``range_max``);
3. each cell changes at most once per scan, occupied winning over free (``computeUpdate``);
4. ``L += log_hit`` or ``L += log_miss`` in float32, clamped to ``[log_clamp_min, log_clamp_max]``;
   never-updated cells hold ``L = 0`` and count as unknown.

Cells are keyed like OctoMap's voxels: cell ``(i, j)`` spans ``[i res, (i + 1) res) x [j res,
(j + 1) res)`` in the map frame. The grid is one array with a key offset; when a scan reaches beyond
it, it is re-allocated with a margin that grows with its size, so growing costs amortised O(1).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.grid import _kernels as _k
from mapyard.grid.config import MappingConfig
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.octree.tree import DEFAULT_SENSOR_MODEL, SensorModel
from mapyard.scan.types import ScanBatch, ScanGeometry

SCANS_PER_CALL = 127  # one cycle of the uint8 marks; bounds the temporary (M, N) arrays


class GridMapper:
    """Accumulates laser scans into a growing log-odds occupancy grid.

    Args:
        resolution: cell edge, metres (finite, > 0).
        sensor_model: hit/miss probabilities, clamping bounds and occupancy threshold.
        clear_max_range: distance up to which non-returns clear, metres (0 disables).
        clear_too_close: let TOO_CLOSE beams clear up to ``clear_max_range``.
        clear_invalid: let INVALID beams clear up to ``clear_max_range``.
        growth_margin: border added around the needed area when the grid grows, metres.
        max_cells: limit on the allocated cells; a scan that would need more raises.

    Attributes:
        num_scans: scans integrated so far.
        num_updates: cell updates so far (each cell at most once per scan).
    """

    def __init__(
        self,
        resolution: float,
        *,
        sensor_model: SensorModel = DEFAULT_SENSOR_MODEL,
        clear_max_range: float = 0.0,
        clear_too_close: bool = False,
        clear_invalid: bool = False,
        growth_margin: float = 5.0,
        max_cells: int = 1 << 26,
    ) -> None:
        _check_positive("resolution", resolution)
        if not isinstance(sensor_model, SensorModel):
            raise ParameterError(f"sensor_model must be a SensorModel, got {type(sensor_model)}")
        for name, value in (("clear_max_range", clear_max_range), ("growth_margin", growth_margin)):
            if not (isinstance(value, float | int) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"{name} must be a finite number >= 0 (metres), got {value!r}")
        if not (isinstance(max_cells, int) and max_cells >= 1):
            raise ParameterError(f"max_cells must be an integer >= 1, got {max_cells!r}")
        self.resolution = float(resolution)
        self.sensor_model = sensor_model
        self.clear_max_range = float(clear_max_range)
        self.clear_too_close = bool(clear_too_close)
        self.clear_invalid = bool(clear_invalid)
        self.max_cells = max_cells
        self._margin = math.ceil(growth_margin / self.resolution)
        self._model = np.array(
            [
                sensor_model.log_hit,
                sensor_model.log_miss,
                sensor_model.log_clamp_min,
                sensor_model.log_clamp_max,
            ],
            np.float32,
        )
        self._key0: tuple[int, int] = (0, 0)  # (col, row) keys of array cell (0, 0)
        self._log_odds = np.zeros((0, 0), np.float32)
        self._marks = np.zeros((0, 0), np.uint8)  # _kernels' per-scan stamps; 0 = never updated
        self._next_mark = _k.FIRST_MARK
        self._dirty: tuple[int, int, int, int] | None = None  # rows, cols stamped since a reset
        self._beam_cache: tuple[ScanGeometry, NDArray[np.float64]] | None = None
        self.num_scans = 0
        self.num_updates = 0

    @classmethod
    def from_config(cls, config: MappingConfig) -> GridMapper:
        """A mapper with the settings of ``config``."""
        return cls(
            config.resolution,
            sensor_model=config.sensor_model,
            clear_max_range=config.clear_max_range,
            clear_too_close=config.clear_too_close,
            clear_invalid=config.clear_invalid,
            growth_margin=config.growth_margin,
            max_cells=config.max_cells,
        )

    # --- state -------------------------------------------------------------------------------
    @property
    def log_odds(self) -> NDArray[np.float32]:
        """(H, W) float32 read-only view of the allocated grid; row 0 = lowest y; 0 = unknown prior.

        Valid until the next ``integrate*`` call (which may re-allocate); ``origin`` places it.
        """
        view = self._log_odds.view()
        view.flags.writeable = False
        return view

    @property
    def known(self) -> NDArray[np.bool_]:
        """(H, W) bool, True where a cell has been updated at least once (aligned with log_odds)."""
        return self._marks != _k.UNKNOWN

    @property
    def origin(self) -> tuple[float, float]:
        """Map-frame (x, y) of the lower-left corner of ``log_odds[0, 0]``, metres."""
        return (self._key0[0] * self.resolution, self._key0[1] * self.resolution)

    # --- integration -------------------------------------------------------------------------
    def integrate(
        self, scan_ranges: ArrayLike, geometry: ScanGeometry, laser_pose: ArrayLike
    ) -> None:
        """Integrate one scan.

        Args:
            scan_ranges: (N,) ranges, metres, REP 117 conventions (``N = geometry.num_beams``).
            geometry: the beam layout.
            laser_pose: (3,) x, y, yaw of the laser in the map frame, metres and radians.

        Raises:
            ParameterError: on a wrong shape or a non-finite pose; when the grid would exceed
                ``max_cells``.
        """
        ranges = np.asarray(scan_ranges)
        pose = np.asarray(laser_pose, dtype=np.float64)
        if pose.shape != (3,):
            raise ParameterError(f"laser_pose must be (3,) x, y, yaw, got shape {pose.shape}")
        self.integrate_ranges(ranges.reshape(1, -1), geometry, pose.reshape(1, 3))

    def integrate_batch(self, batch: ScanBatch, laser_poses: ArrayLike) -> None:
        """Integrate the scans of ``batch`` in order; ``laser_poses`` is (M, 3) in the map frame."""
        self.integrate_ranges(batch.ranges, batch.geometry, laser_poses)

    def integrate_ranges(
        self, ranges: ArrayLike, geometry: ScanGeometry, laser_poses: ArrayLike
    ) -> None:
        """Integrate M scans given as (M, N) ranges (metres) with (M, 3) map-frame laser poses."""
        r = np.asarray(ranges)
        poses = np.asarray(laser_poses, dtype=np.float64)
        if not isinstance(geometry, ScanGeometry):
            raise ParameterError(f"geometry must be a ScanGeometry, got {type(geometry)}")
        if (
            r.ndim != 2
            or r.shape[1] != geometry.num_beams
            or not (np.issubdtype(r.dtype, np.floating) or np.issubdtype(r.dtype, np.integer))
        ):
            raise ParameterError(
                f"ranges must be (M, {geometry.num_beams}) numbers, got {r.shape} {r.dtype}"
            )
        if poses.shape != (len(r), 3) or not np.all(np.isfinite(poses)):
            raise ParameterError(f"laser poses must be ({len(r)}, 3) finite, got {poses.shape}")
        directions = self._directions(geometry)
        start = 0
        while start < len(r):
            if self._next_mark > _k.LAST_MARK - 1:
                self._reset_marks()
            room = (_k.LAST_MARK + 1 - self._next_mark) // 2  # scans until the uint8 marks wrap
            stop = min(len(r), start + min(room, SCANS_PER_CALL))
            chunk = np.asarray(r[start:stop], np.float64)
            self._integrate_chunk(chunk, geometry, poses[start:stop], directions)
            start = stop

    def _directions(self, geometry: ScanGeometry) -> NDArray[np.float64]:
        """(2, N) cos and sin of the beam angles, kept for the last geometry seen."""
        if self._beam_cache is None or self._beam_cache[0] != geometry:
            angles = geometry.angles
            self._beam_cache = (geometry, np.stack([np.cos(angles), np.sin(angles)]))
        return self._beam_cache[1]

    def _integrate_chunk(
        self,
        ranges: NDArray[np.float64],
        geometry: ScanGeometry,
        poses: NDArray[np.float64],
        directions: NDArray[np.float64],
    ) -> None:
        lengths, hits, use = self._beam_lengths(ranges, geometry)
        # beam ends in global cell units: (pose ⊕ (L cos a, L sin a)) / resolution
        inv = 1.0 / self.resolution
        c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
        lengths *= inv
        ends_x = (poses[:, 0:1] * inv + lengths * (c * directions[0] - s * directions[1]))[use]
        ends_y = (poses[:, 1:2] * inv + lengths * (s * directions[0] + c * directions[1]))[use]
        origins = poses[:, :2] * inv
        bounds = np.zeros(len(poses) + 1, np.int64)
        np.cumsum(use.sum(axis=1), out=bounds[1:])
        x = np.concatenate([ends_x, origins[:, 0]])
        y = np.concatenate([ends_y, origins[:, 1]])
        lo = (math.floor(x.min()), math.floor(y.min()))
        hi = (math.floor(x.max()), math.floor(y.max()))
        self._reserve(lo, hi)
        self._stamped(lo, hi)
        self.num_updates += int(
            _k.integrate_scans(
                self._log_odds,
                self._marks,
                self._next_mark,
                self._key0[0],
                self._key0[1],
                origins,
                ends_x,
                ends_y,
                hits[use],
                bounds,
                self._model,
            )
        )
        self._next_mark += 2 * len(poses)
        self.num_scans += len(poses)

    def _beam_lengths(
        self, ranges: NDArray[np.float64], geometry: ScanGeometry
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """Per beam the traced length, whether its end cell is an obstacle, whether it is used.

        Classifies as ``scan.types.range_status`` (REP 117) does, in fewer array passes: NaN fails
        every comparison, ``-inf`` is below ``range_min``, ``+inf`` at or above ``range_max``.
        """
        hits = (ranges >= geometry.range_min) & (ranges < geometry.range_max)  # RETURN
        reach = min(self.clear_max_range, geometry.range_max)
        if reach <= 0.0:
            return np.where(hits, ranges, 0.0), hits, hits
        clear = ranges >= geometry.range_max  # MAX_RANGE
        if self.clear_too_close:
            clear |= ranges < geometry.range_min  # TOO_CLOSE
        if self.clear_invalid:
            clear |= np.isnan(ranges)  # INVALID
        return np.where(hits, ranges, reach), hits, hits | clear

    # --- storage -----------------------------------------------------------------------------
    def _reserve(self, lo: tuple[int, int], hi: tuple[int, int]) -> None:
        """Make keys ``lo..hi`` (col, row), inclusive, addressable; re-allocate with margin."""
        height, width = self._log_odds.shape
        (k0x, k0y), (k1x, k1y) = self._key0, (self._key0[0] + width - 1, self._key0[1] + height - 1)
        if width and k0x <= lo[0] and k0y <= lo[1] and hi[0] <= k1x and hi[1] <= k1y:
            return
        if width == 0:
            m = self._margin
            n0, n1 = (lo[0] - m, lo[1] - m), (hi[0] + m, hi[1] + m)
        else:
            # grow by at least half the current size on each side that needs it: amortised O(1)
            px, py = max(self._margin, width // 2), max(self._margin, height // 2)
            n0 = (lo[0] - px if lo[0] < k0x else k0x, lo[1] - py if lo[1] < k0y else k0y)
            n1 = (hi[0] + px if hi[0] > k1x else k1x, hi[1] + py if hi[1] > k1y else k1y)
        new_w, new_h = n1[0] - n0[0] + 1, n1[1] - n0[1] + 1
        if new_w * new_h > self.max_cells:
            raise ParameterError(
                f"the grid would need {new_w} x {new_h} cells, more than max_cells="
                f"{self.max_cells}; check the poses and ranges or raise max_cells"
            )
        log_odds = np.zeros((new_h, new_w), np.float32)
        marks = np.zeros((new_h, new_w), np.uint8)
        if width:
            c0, r0 = k0x - n0[0], k0y - n0[1]
            log_odds[r0 : r0 + height, c0 : c0 + width] = self._log_odds
            np.minimum(self._marks, _k.KNOWN, out=marks[r0 : r0 + height, c0 : c0 + width])
        self._log_odds, self._marks = log_odds, marks
        self._key0 = n0
        self._next_mark, self._dirty = _k.FIRST_MARK, None

    def _stamped(self, lo: tuple[int, int], hi: tuple[int, int]) -> None:
        """Note that keys ``lo..hi`` (col, row) may get stamps, for the next reset."""
        c0, r0 = lo[0] - self._key0[0], lo[1] - self._key0[1]
        c1, r1 = hi[0] - self._key0[0] + 1, hi[1] - self._key0[1] + 1
        if self._dirty is not None:
            r0, r1 = min(r0, self._dirty[0]), max(r1, self._dirty[1])
            c0, c1 = min(c0, self._dirty[2]), max(c1, self._dirty[3])
        self._dirty = (r0, r1, c0, c1)

    def _reset_marks(self) -> None:
        """Turn the stamps of past scans into KNOWN, so the uint8 marks can start over."""
        if self._dirty is not None:
            r0, r1, c0, c1 = self._dirty
            block = self._marks[r0:r1, c0:c1]
            np.minimum(block, _k.KNOWN, out=block)
        self._next_mark, self._dirty = _k.FIRST_MARK, None

    # --- output ------------------------------------------------------------------------------
    def to_occupancy_grid(self, *, trinary: bool = True, crop: bool = True) -> OccupancyGrid:
        """The map as an OccupancyGrid (nav_msgs conventions, origin = lower-left corner, yaw 0).

        Args:
            trinary: True: -1 never updated, 100 at or above the occupancy threshold, else 0.
                False: -1 never updated, else the occupancy probability in percent (0..100).
            crop: shrink to the bounding box of the updated cells (else the whole allocation).

        Returns:
            The grid; 0 x 0 when nothing has been updated and ``crop`` is set.
        """
        known = self._marks != _k.UNKNOWN
        rows, cols = np.nonzero(known.any(axis=1))[0], np.nonzero(known.any(axis=0))[0]
        if crop and len(rows):
            r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        elif crop:
            r0 = r1 = c0 = c1 = 0
        else:
            r0, r1, c0, c1 = 0, known.shape[0], 0, known.shape[1]
        log_odds, known = self._log_odds[r0:r1, c0:c1], known[r0:r1, c0:c1]
        if trinary:
            threshold = np.float32(self.sensor_model.log_threshold)
            data = np.where(log_odds >= threshold, 100, 0).astype(np.int8)
        else:
            p = 1.0 - 1.0 / (1.0 + np.exp(log_odds.astype(np.float64)))
            data = np.rint(100.0 * p).astype(np.int8)
        data[~known] = -1
        x0 = (self._key0[0] + int(c0)) * self.resolution
        y0 = (self._key0[1] + int(r0)) * self.resolution
        return OccupancyGrid(data=data, resolution=self.resolution, origin=(x0, y0, 0.0))


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
