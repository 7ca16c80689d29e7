"""Occupancy grid mapping settings as one validated model (a CLI run records it beside its map)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from mapyard.octree.tree import SensorModel


class MappingConfig(BaseModel):
    """Parameters of :class:`mapyard.grid.mapping.GridMapper`.

    Attributes:
        resolution: cell edge, metres.
        prob_hit, prob_miss: occupancy probability an end cell / a passed cell moves towards
            (OctoMap's defaults 0.7 and 0.4).
        clamp_min, clamp_max: probability bounds of every cell (OctoMap's 0.1192 and 0.971).
        occupancy_threshold: probability at or above which a cell is occupied (0.5).
        clear_max_range: max-range beams (and, if enabled, too-close and invalid ones) clear cells
            up to this distance, metres, capped at the scanner's ``range_max``; 0 disables.
        clear_too_close: let TOO_CLOSE beams (REP 117 ``-inf``) clear like max-range beams.
        clear_invalid: let INVALID beams (``NaN``) clear like max-range beams.
        growth_margin: extra border, metres, allocated whenever the grid has to grow.
        max_cells: limit on the cells of the allocated grid (memory guard: 5 bytes per cell).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    resolution: float = Field(default=0.05, gt=0.0, allow_inf_nan=False)
    prob_hit: float = Field(default=0.7, gt=0.5, lt=1.0)
    prob_miss: float = Field(default=0.4, gt=0.0, lt=0.5)
    clamp_min: float = Field(default=0.1192, gt=0.0, lt=1.0)
    clamp_max: float = Field(default=0.971, gt=0.0, lt=1.0)
    occupancy_threshold: float = Field(default=0.5, gt=0.0, lt=1.0)
    clear_max_range: float = Field(default=0.0, ge=0.0, allow_inf_nan=False)
    clear_too_close: bool = False
    clear_invalid: bool = False
    growth_margin: float = Field(default=5.0, ge=0.0, allow_inf_nan=False)
    max_cells: int = Field(default=1 << 26, ge=1)

    @model_validator(mode="after")
    def _consistent_sensor_model(self) -> MappingConfig:
        self.sensor_model  # noqa: B018 - SensorModel checks the ordering of the probabilities
        return self

    @property
    def sensor_model(self) -> SensorModel:
        """The occupancy parameters as OctoMap's sensor model."""
        return SensorModel(
            prob_hit=self.prob_hit,
            prob_miss=self.prob_miss,
            clamp_min=self.clamp_min,
            clamp_max=self.clamp_max,
            occupancy_threshold=self.occupancy_threshold,
        )
