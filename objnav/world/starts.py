"""Where an episode starts and what counts as its goal: the target's footprints in the scene, and
the start pose drawn from the free space a robot can leave to reach them."""

from __future__ import annotations

import math

import numpy as np

from objnav.world.errors import EpisodeError
from objnav.world.geometry import Rect
from objnav.world.reachability import FreeSpace, distance_to_rects
from objnav.world.robot import PlanarPose
from objnav.world.scene import Scene


def target_footprints(scene: Scene, target: str) -> list[Rect]:
    rects = [f.footprint for f in scene.furniture if f.coco_class == target]
    rects += [o.footprint for o in scene.objects if o.coco_class == target]
    if not rects:
        classes = sorted({cls for _, cls in scene.detectables()})
        raise EpisodeError(f"{scene.source or scene.name}: no {target!r} in the scene "
                       f"(it has: {', '.join(classes)})")
    return rects


def sample_start(space: FreeSpace, targets: list[Rect], rng: np.random.Generator,
                 min_distance: float, success_radius: float, where: str = "") -> PlanarPose:
    """A random pose the robot can leave (``FreeSpace.leavable``: its footprint clear and a
    path as wide as the robot plus clearance from there to a cell that sees the target within
    ``success_radius``, where the shortest-path metric ends), at least
    ``min_distance`` from the target. The draw is the one made before starts had to be
    leavable, from every free cell connected to the target, and is made once more, among the
    leavable cells only, when that one is not leavable: so every start drawn before that was
    leavable stays the same, and each leavable cell is still as likely as any other. ``where``
    leads the error's message (the scene file and the target)."""
    goal_regions: set[int] = set()
    for rect in targets:
        goal_regions |= space.regions_near(rect, success_radius)
    rows, cols = np.nonzero(space.free & np.isin(space.regions, sorted(goal_regions)))
    xs = space.origin[0] + (cols + 0.5) * space.resolution  # as FreeSpace.centre computes them
    ys = space.origin[1] + (rows + 0.5) * space.resolution
    distance = distance_to_rects(targets, xs, ys)
    for k in np.nonzero(np.abs(distance - min_distance) < 1e-9)[0]:  # a tie: the exact method
        distance[k] = min(r.distance_to_point(float(xs[k]), float(ys[k])) for r in targets)
    far = distance >= min_distance
    candidates = [(int(row), int(col)) for row, col in zip(rows[far], cols[far], strict=True)]
    leavable = space.leavable(targets, success_radius)
    valid = [k for k, cell in enumerate(candidates) if leavable[cell]]
    if not valid:
        raise EpisodeError(f"{where}no start pose the robot can leave reaches a cell within "
                           f"{success_radius} m of the target that sees it past the walls, "
                           f"from {min_distance} m or more away")
    pick = int(rng.integers(len(candidates)))
    if not leavable[candidates[pick]]:
        pick = valid[int(rng.integers(len(valid)))]
    x, y = space.centre(*candidates[pick])
    return PlanarPose(x, y, float(rng.uniform(-math.pi, math.pi)))
