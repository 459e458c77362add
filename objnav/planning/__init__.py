"""Planning: a local obstacle grid and fast-marching paths over it."""

from objnav.planning.fmm import FastMarchingPlanner, PlanStatus
from objnav.planning.grid import ObstacleGrid

__all__ = ["FastMarchingPlanner", "ObstacleGrid", "PlanStatus"]
