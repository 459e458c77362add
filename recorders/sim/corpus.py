"""Sim corpora: random views in generated apartments, seen through the oracle detector."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from objnav.perception import CameraFrame, OracleConfig, OracleDetector
from objnav.semantic.corpus import ImageObjects
from objnav.world.camera import CameraConfig
from objnav.world.reachability import free_space
from recorders.sim.generator import generate_scene
from recorders.sim.world import SimWorld, instance_table


def render_views(scene_seeds: Sequence[int], views_per_scene: int, seed: int = 0,
                 camera: CameraConfig | None = None, oracle: OracleConfig | None = None,
                 progress: Callable[[int], None] | None = None) -> list[ImageObjects]:
    """Objects seen from ``views_per_scene`` random free poses in each generated scene."""
    camera = camera or CameraConfig()
    images = []
    for scene_seed in scene_seeds:
        scene = generate_scene(scene_seed)
        rng = np.random.default_rng([seed, scene_seed])
        space = free_space(scene, 0.18)
        rows, cols = np.nonzero(space.free)
        with SimWorld(scene, camera, rng) as world:
            detector = OracleDetector(instance_table(world.instances), oracle)
            for view in range(views_per_scene):
                k = int(rng.integers(len(rows)))
                x, y = space.centre(int(rows[k]), int(cols[k]))
                yaw = float(rng.uniform(-math.pi, math.pi))
                frame = world.render(x, y, yaw)
                detections = detector.detect(CameraFrame(view, camera.intrinsics, frame.rgb,
                                                         frame.depth_mm, frame.instances))
                room = scene.room_at(x, y)
                images.append(ImageObjects(
                    source=f"generated-{scene_seed}", image_id=f"view-{view}",
                    objects=tuple((d.class_name, d.box) for d in detections),
                    place_type=room.type.value if room else ""))
                if progress is not None:
                    progress(1)
    return images
