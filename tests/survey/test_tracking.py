"""Track ids, confirmation, ends and history on hand-made clusters."""

from __future__ import annotations

import numpy as np

from mapyard.survey.evidence import CellEvidence
from mapyard.survey.tracking import Tracker


def _cluster(cells, first=0.0, last=1.0, dwell=0.0) -> CellEvidence:
    c = np.asarray(cells, np.int64)
    n = len(c)
    return CellEvidence(
        c,
        np.zeros((n, 2)),
        np.ones(n, np.float32),
        np.full(n, first),
        np.full(n, last),
        np.full(n, dwell),
        np.arange(n),
    )


def test_an_area_keeps_its_id_and_ends_when_it_clears() -> None:
    tr = Tracker(100, min_dwell=5.0)
    tr.update([_cluster([1, 2, 3], dwell=1.0)], 1.0)
    (track,) = tr.active
    assert track.id == 1 and track.confirmed_at is None
    confirmed = tr.update([_cluster([2, 3, 4], dwell=6.0, last=6.0)], 6.0)
    assert confirmed == [track] and tr.active[0].id == 1 and track.confirmed_at == 6.0
    assert track.last_seen == 6.0 and track.cells.tolist() == [2, 3, 4]
    tr.update([], 7.0)
    assert tr.active == [] and tr.history == [track]
    assert track.ended_at == 7.0 and track.end_reason == "cleared"


def test_tentative_tracks_that_end_are_counted_not_kept() -> None:
    tr = Tracker(100, min_dwell=5.0)
    tr.update([_cluster([10, 11], dwell=0.5)], 1.0)
    tr.update([], 2.0)
    assert tr.history == [] and tr.transients == 1


def test_merge_and_split() -> None:
    tr = Tracker(100, min_dwell=0.0)
    tr.update([_cluster([1, 2, 3]), _cluster([7, 8])], 1.0)
    a, b = tr.active
    tr.update([_cluster([1, 2, 3, 5, 7, 8])], 2.0)  # the two grew together: the larger keeps it
    assert [t.id for t in tr.active] == [a.id]
    assert tr.history == [b] and b.end_reason == f"merged into {a.id}"
    tr.update([_cluster([1, 2, 3]), _cluster([7, 8])], 3.0)  # split again: the rest is new
    assert [t.id for t in tr.active] == [a.id, 3]


def test_old_cells_do_not_mislead_later_passes() -> None:
    # a track moves off cells 1..3; another cluster later on those cells is a new area
    tr = Tracker(100, min_dwell=0.0)
    tr.update([_cluster([1, 2, 3])], 1.0)
    tr.update([_cluster([3, 4, 5])], 2.0)
    tr.update([_cluster([4, 5]), _cluster([1, 2])], 3.0)
    assert [t.id for t in tr.active] == [1, 2]
