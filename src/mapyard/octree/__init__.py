"""OctoMap octrees as flat leaf arrays: the type (``tree``), codec (``io``), ``structure``."""

from mapyard.octree.io import (
    decode_octree,
    encode_bt,
    encode_ot,
    parse_header,
    read_octree,
    write_octree,
)
from mapyard.octree.structure import prune, sort_leaves, to_max_likelihood
from mapyard.octree.tree import (
    DEFAULT_SENSOR_MODEL,
    KEY_OFFSET,
    TREE_DEPTH,
    OcTree,
    SensorModel,
    coord_to_key,
    empty_tree,
    logodds,
    probability,
)

__all__ = [
    "DEFAULT_SENSOR_MODEL",
    "KEY_OFFSET",
    "TREE_DEPTH",
    "OcTree",
    "SensorModel",
    "coord_to_key",
    "decode_octree",
    "empty_tree",
    "encode_bt",
    "encode_ot",
    "logodds",
    "parse_header",
    "probability",
    "prune",
    "read_octree",
    "sort_leaves",
    "to_max_likelihood",
    "write_octree",
]
