"""Planning: fast-marching paths over an obstacle grid (the map's, or one grown from depth)."""

from objnav.planning.fmm import FastMarchingPlanner, Plan, PlanStatus
from objnav.planning.grid import ObstacleGrid, PlanningGrid

__all__ = ["FastMarchingPlanner", "ObstacleGrid", "Plan", "PlanStatus", "PlanningGrid"]
