"""Reference margins and the settings models, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from mapyard.errors import ParameterError
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.survey.config import EvidenceConfig, SurveyConfig, dwell_bound, logit
from mapyard.survey.reference import Reference


def _grid() -> OccupancyGrid:
    data = np.zeros((11, 11), np.int8)
    data[5, 5] = 100  # one occupied cell in the middle
    data[0, :] = -1  # the bottom row never seen
    return OccupancyGrid(data, 0.1, (-0.5, -0.5, 0.0))


def test_margin_is_a_disk_of_cells_around_obstacles() -> None:
    ref = Reference.from_map(_grid())  # default margin: 2 x 0.1 m = 2 cells
    assert ref.margin_cells == 2
    ex = ref.excluded
    # the 13 cells within 2 cells of (5, 5) (EDT between centres), plus the unknown bottom row
    assert ex[1:].sum() == 13 and ex[0].all()
    assert ex[5, 7] and ex[7, 5] and ex[6, 6] and not ex[7, 7] and not ex[5, 8]


def test_candidates_by_position() -> None:
    ref = Reference.from_map(_grid(), margin=0.1)  # 1 cell
    pts = np.array(
        [
            [0.0, 0.0],  # the obstacle cell (5, 5) spans [-0.05, 0.05)
            [0.12, 0.0],  # cell (6, 5): inside the margin
            [0.3, 0.3],  # free, far: a candidate
            [0.0, -0.48],  # row 0: unknown in the base map
            [9.0, 0.0],  # outside the map
            [np.nan, 0.0],
        ]
    )
    ok, flat = ref.candidates(pts)
    assert ok.tolist() == [False, False, True, False, False, False]
    assert flat[2] == 8 * 11 + 8 and flat[4] == -1 and flat[5] == -1


def test_rotated_or_bad_maps_are_refused() -> None:
    with pytest.raises(ParameterError, match="yaw 0"):
        Reference.from_map(OccupancyGrid(np.zeros((3, 3), np.int8), 0.1, (0, 0, 0.5)))
    with pytest.raises(ParameterError, match="margin"):
        Reference.from_map(_grid(), margin=math.inf)


def test_settings_are_validated() -> None:
    with pytest.raises(ValidationError):
        SurveyConfig.model_validate({"evidence": {"prob_hit": 0.7, "typo": 1}})
    with pytest.raises(ValidationError, match="forget_below"):
        EvidenceConfig(forget_below=0.9)
    cfg = SurveyConfig.model_validate({"tracking": {"min_dwell": 4}})
    assert cfg.tracking.min_dwell == 4.0
    hit, miss, _, hi, occ, forget = EvidenceConfig().log_odds
    assert hit == pytest.approx(math.log(0.7 / 0.3)) and forget == 0.0
    # the documented counts: 2 hits to occupied, 6 misses from saturation to clear, 9 to forget
    assert hit < occ <= 2 * hit
    assert hi + 5 * miss >= occ > hi + 6 * miss
    assert hi + 8 * miss >= forget > hi + 9 * miss
    assert logit(0.5) == 0.0


def test_dwell_bound_by_hand() -> None:
    # R = 0.25 m, 1 m/s, 5 cm cells, no noise: c' = 0.0707, 2 sqrt(2 R c') + c' = 0.447 s
    band = 0.05 * math.sqrt(2)
    assert dwell_bound(0.25, 1.0, 0.05) == pytest.approx(2 * math.sqrt(0.5 * band) + band)
    assert dwell_bound(0.25, 1.0, 0.05, 0.012) < 0.7
    with pytest.raises(ParameterError):
        dwell_bound(0.25, 0.0, 0.05)
