"""Stage 5, tracking: an area keeps its id while it stays, and ends with a time when it clears.

Each clustering pass hands the tracker the clusters of occupied cells. A cluster continues the
track it shares the most cells with (each track continues into at most one cluster, the largest
overlap first); a cluster that shares none starts a new track; a track that no cluster continues
has ended: ``cleared`` if none of its cells is occupied any more, ``merged`` if its cells now
belong to a cluster that continues another (older) track. A split keeps the id on the part with
the larger overlap; the other part is a new track.

A track is *confirmed* once one of its cells has dwelt ``min_dwell`` seconds (occupied, with hits;
``evidence``); until then it is tentative. Tentative tracks that end (people passing, noise) are
counted, not kept; confirmed ones go to the history with ``ended_at``, the pass time at which
they were found gone (the removal happened between ``last_seen`` and ``ended_at``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import ParameterError
from mapyard.survey.evidence import CellEvidence
from mapyard.survey.measure import Measurement


@dataclass(slots=True)
class Track:
    """One area's life (mutable while the survey runs; ``Area`` is the frozen view).

    Attributes:
        id: stable id, from 1.
        cells: (n,) int64 flat cells at the last pass.
        first_seen, last_seen: first and last hit of its cells, seconds.
        dwell: longest dwell of a cell so far, seconds.
        confirmed_at: pass time it was confirmed, None while tentative.
        ended_at, end_reason: pass time and ``cleared`` / ``merged into N``; None while active.
        measurement: the latest measurement (None before the first); measured_at: its time.
        best: the measurement from the most points, kept for the history.
    """

    id: int
    cells: NDArray[np.int64]
    first_seen: float
    last_seen: float
    dwell: float = 0.0
    confirmed_at: float | None = None
    ended_at: float | None = None
    end_reason: str | None = None
    measurement: Measurement | None = None
    measured_at: float = -np.inf
    measured_cells: int = 0
    best: Measurement | None = field(default=None, repr=False)

    def measured(self, m: Measurement, time: float) -> None:
        """Store a new measurement taken at ``time``."""
        self.measurement, self.measured_at, self.measured_cells = m, time, len(self.cells)
        if self.best is None or m.n_points >= self.best.n_points:
            self.best = m


class Tracker:
    """Tracks clusters over passes.

    Args:
        num_cells: cells of the grid (H * W), for the cell-to-track table.
        min_dwell: seconds a cell must dwell before its track is confirmed.
    """

    def __init__(self, num_cells: int, min_dwell: float) -> None:
        if not (isinstance(num_cells, int) and num_cells > 0):
            raise ParameterError(f"num_cells must be an integer > 0, got {num_cells!r}")
        if not min_dwell >= 0:
            raise ParameterError(f"min_dwell must be >= 0 seconds, got {min_dwell!r}")
        self.min_dwell = float(min_dwell)
        self._owner = np.full(num_cells, -1, np.int64)  # index into self.active
        self.active: list[Track] = []
        self.history: list[Track] = []
        self.transients = 0
        self._next_id = 1

    def update(self, clusters: list[CellEvidence], time: float) -> list[Track]:
        """Associate this pass's clusters with the tracks; returns the tracks confirmed now."""
        links = self._links(clusters)
        taken_tracks: set[int] = set()
        taken_clusters: set[int] = set()
        continued: dict[int, int] = {}
        for _, c, t in sorted(links, key=lambda x: (-x[0], x[2], x[1])):
            if c not in taken_clusters and t not in taken_tracks:
                continued[c] = t
                taken_clusters.add(c)
                taken_tracks.add(t)
        for track in self.active:  # forget the old cells before the tracks take their new ones
            self._owner[track.cells] = -1
        survivors: list[Track] = []
        confirmed: list[Track] = []
        for c, cluster in enumerate(clusters):
            track = self.active[continued[c]] if c in continued else self._new(cluster)
            if self._refresh(track, cluster, time):
                confirmed.append(track)
            survivors.append(track)
        merged_into = {t: continued_id for t, continued_id in self._merges(links, continued)}
        for t, track in enumerate(self.active):
            if t not in taken_tracks:
                self._end(track, time, merged_into.get(t))
        self._reindex(survivors)
        return confirmed

    def _links(self, clusters: list[CellEvidence]) -> list[tuple[int, int, int]]:
        """(overlap, cluster, track) for every cluster-track pair sharing cells."""
        links = []
        for c, cluster in enumerate(clusters):
            owners = self._owner[cluster.cells]
            owners = owners[owners >= 0]
            if len(owners):
                counts = np.bincount(owners)
                links += [(int(counts[t]), c, int(t)) for t in np.flatnonzero(counts)]
        return links

    def _merges(
        self, links: list[tuple[int, int, int]], continued: dict[int, int]
    ) -> list[tuple[int, int]]:
        """(ended track, id it merged into) for tracks whose cells went to a continued cluster."""
        out = []
        for _, c, t in links:
            if c in continued and continued[c] != t:
                out.append((t, self.active[continued[c]].id))
        return out

    def _new(self, cluster: CellEvidence) -> Track:
        track = Track(
            self._next_id,
            cluster.cells,
            float(cluster.first_hit.min()),
            float(cluster.last_hit.max()),
        )
        self._next_id += 1
        return track

    def _refresh(self, track: Track, cluster: CellEvidence, time: float) -> bool:
        """Update a track from its cluster; True if this made it confirmed."""
        track.cells = cluster.cells
        track.last_seen = max(track.last_seen, float(cluster.last_hit.max()))
        dwell = np.nan_to_num(cluster.dwell, nan=0.0)
        track.dwell = max(track.dwell, float(dwell.max()))
        if track.confirmed_at is None and track.dwell >= self.min_dwell:
            track.confirmed_at = time
            return True
        return False

    def _end(self, track: Track, time: float, merged_into: int | None) -> None:
        if track.confirmed_at is None:
            self.transients += 1
            return
        track.ended_at = time
        track.end_reason = "cleared" if merged_into is None else f"merged into {merged_into}"
        self.history.append(track)

    def _reindex(self, tracks: list[Track]) -> None:
        for i, track in enumerate(tracks):
            self._owner[track.cells] = i
        self.active = tracks
