"""2D occupancy grids (``occupancy``) and their map_server codec (``io``)."""

from mapyard.grid.io import read_map, save_map
from mapyard.grid.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid", "read_map", "save_map"]
