"""Mapping: keyframe clouds fused into an OctoMap and projected to the 2-D passable grid."""

from objnav.mapping.errors import MappingError
from objnav.mapping.grid import FREE, OCCUPIED, UNKNOWN, PassableGrid
from objnav.mapping.mapper import Mapper, MappingConfig
from objnav.mapping.octree import OccupancyOctree

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "Mapper", "MappingConfig", "MappingError",
           "OccupancyOctree", "PassableGrid"]
