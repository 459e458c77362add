"""The scene built in PyBullet (DIRECT mode) and rendered with its CPU TinyRenderer."""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import TracebackType
from typing import Self

import numpy as np
import numpy.typing as npt

from recorders.sim.quiet import quiet_stdout

with quiet_stdout():  # PyBullet prints its build time from C on import
    import pybullet

from objnav.messages.convert import depth_to_millimetres
from objnav.world.camera import CameraConfig
from objnav.world.geometry import Rect, rects_overlap
from objnav.world.scene import Scene, Shape
from recorders.sim.camera import kinect_noise
from recorders.sim.textures import texture_file

WALL_PIECE_M = 1.5
DoorEnds = tuple[tuple[float, float], list[tuple[float, float]]]  # centre, the two jambs
FLOOR_TILE_M = 1.25
# Where bodies are parked while they cannot be seen (far beyond the far plane: next to free).
PARKED = (1.0e4, 1.0e4, -1.0e4)
# Closer than this to a door, the camera may see two rooms at once: nothing is culled.
DOOR_NEAR_M = 0.6


@dataclass(frozen=True)
class Frame:
    rgb: npt.NDArray[np.uint8]
    depth_mm: npt.NDArray[np.uint16]
    instances: npt.NDArray[np.uint16]


@dataclass(frozen=True)
class Instance:
    """A detectable thing of the scene: instance ids start at 1 (0 is background)."""

    instance_id: int
    name: str
    coco_class: str


class SimWorld:
    """One PyBullet client holding the scene; renders frames from camera poses."""

    def __init__(self, scene: Scene, camera: CameraConfig, rng: np.random.Generator,
                 cull: bool = True) -> None:
        self.scene = scene
        self.cull = cull
        self.camera = camera
        self._rng = rng
        with quiet_stdout():
            self._client = pybullet.connect(pybullet.DIRECT)
        self._textures: dict[str, int] = {}
        self.instances: list[Instance] = []
        self._body_instance: dict[int, int] = {}
        # Per body: footprint, home position and orientation; and the bodies parked now.
        self._footprints: dict[int, Rect] = {}
        self._homes: dict[int, tuple[list[float], list[float]]] = {}
        self._parked: set[int] = set()
        self._build()
        self._prepare_culling()
        # Instance id by body id + 1 (segmentation says -1 for no body); every body has an
        # entry, 0 for walls and floors.
        self._lut = np.zeros(max(self._footprints, default=0) + 2, dtype=np.uint16)
        for body, instance in self._body_instance.items():
            self._lut[body + 1] = instance
        self._projection = pybullet.computeProjectionMatrixFOV(
            camera.vfov_deg, camera.width / camera.height, camera.near_m, camera.far_m,
            physicsClientId=self._client)

    # --- building -----------------------------------------------------------------------------

    def _texture(self, name: str) -> int:
        if name not in self._textures:
            self._textures[name] = pybullet.loadTexture(str(texture_file(name)),
                                                        physicsClientId=self._client)
        return self._textures[name]

    def _body(self, shape: Shape, size: tuple[float, float, float], position: tuple[float, ...],
              yaw: float, colour: tuple[float, float, float], texture: str | None) -> int:
        rgba = [*colour, 1.0]
        if shape is Shape.BOX:
            visual = pybullet.createVisualShape(pybullet.GEOM_BOX,
                                                halfExtents=[s / 2 for s in size],
                                                rgbaColor=rgba, physicsClientId=self._client)
        elif shape is Shape.CYLINDER:
            visual = pybullet.createVisualShape(pybullet.GEOM_CYLINDER,
                                                radius=min(size[0], size[1]) / 2, length=size[2],
                                                rgbaColor=rgba, physicsClientId=self._client)
        else:
            visual = pybullet.createVisualShape(pybullet.GEOM_SPHERE, radius=min(size) / 2,
                                                rgbaColor=rgba, physicsClientId=self._client)
        orientation = list(pybullet.getQuaternionFromEuler([0, 0, yaw]))
        body = int(pybullet.createMultiBody(
            baseMass=0, baseVisualShapeIndex=visual, basePosition=list(position),
            baseOrientation=orientation, physicsClientId=self._client))
        self._footprints[body] = Rect(position[0], position[1], size[0], size[1], yaw)
        self._homes[body] = (list(position), orientation)
        if texture is not None:
            pybullet.changeVisualShape(body, -1, textureUniqueId=self._texture(texture),
                                       rgbaColor=[1, 1, 1, 1], physicsClientId=self._client)
        return body

    def _detectable(self, body: int, name: str, coco_class: str) -> None:
        instance_id = len(self.instances) + 1
        self.instances.append(Instance(instance_id, name, coco_class))
        self._body_instance[body] = instance_id

    def _build(self) -> None:
        # TinyRenderer draws bodies in creation order and skips shading hidden fragments, so
        # the things most often in front go first: objects, furniture, walls, and floors last.
        scene = self.scene
        detectable: dict[str, int] = {}
        for obj in scene.objects:
            base = scene.object_base_height(obj)
            detectable[obj.name] = self._body(
                obj.shape, obj.size, (obj.center[0], obj.center[1], base + obj.size[2] / 2),
                obj.yaw, obj.color, None)
        for furniture in scene.furniture:
            detectable[furniture.name] = self._body(
                Shape.BOX, furniture.size,
                (furniture.center[0], furniture.center[1], furniture.size[2] / 2), furniture.yaw,
                furniture.color, furniture.texture)
        for name, coco_class in scene.detectables():  # instance ids in scene-file order
            self._detectable(detectable[name], name, coco_class)
        for wall in scene.walls():
            # Pieces of at most WALL_PIECE_M, so that the texture keeps its detail on long walls.
            r = wall.rect
            along_x = r.sx >= r.sy
            length = r.sx if along_x else r.sy
            pieces = max(1, math.ceil(length / WALL_PIECE_M))
            piece = length / pieces
            for k in range(pieces):
                offset = -length / 2 + piece * (k + 0.5)
                cx, cy = (r.cx + offset, r.cy) if along_x else (r.cx, r.cy + offset)
                size = (piece, r.sy, wall.height) if along_x else (r.sx, piece, wall.height)
                self._body(Shape.BOX, size, (cx, cy, wall.height / 2), 0.0, (1, 1, 1), "plaster")
        for room in scene.rooms:
            # Tiles rather than one slab: TinyRenderer scans each triangle's bounding box, and
            # small tiles keep those boxes tight (and the texture at a sensible scale).
            (x0, y0), (x1, y1) = room.min, room.max
            nx, ny = math.ceil((x1 - x0) / FLOOR_TILE_M), math.ceil((y1 - y0) / FLOOR_TILE_M)
            sx, sy = (x1 - x0) / nx, (y1 - y0) / ny
            for i in range(nx):
                for j in range(ny):
                    self._body(Shape.BOX, (sx, sy, 0.02),
                               (x0 + (i + 0.5) * sx, y0 + (j + 0.5) * sy, -0.01), 0.0, (1, 1, 1),
                               room.floor)

    # --- rendering ----------------------------------------------------------------------------

    def _visible_bodies(self, x: float, y: float) -> set[int] | None:
        """Bodies that can be in view from (x, y), or None for all of them.

        Rooms are closed but for their doors, so from inside a room only what lies in it, or
        within the angle of one of its doors, can be seen. The test is conservative: it keeps
        everything that might be visible, so culling never changes a rendered pixel (a test
        compares culled and full renders).
        """
        scene = self.scene
        index = next((i for i, r in enumerate(scene.rooms)
                      if r.contains(x, y, scene.wall_thickness + 0.05)), None)
        if index is None:
            return None
        inside, doors = self._room_sets[index]
        if any(math.hypot(cx - x, cy - y) < DOOR_NEAR_M for (cx, cy), _ in doors):
            return None
        others = self._outside[index]
        if not doors or not others.size:
            return set(inside)
        corners = self._corners[others]  # (bodies, 4, 2)
        keep = np.zeros(len(others), dtype=bool)
        body_angles = np.arctan2(corners[:, :, 1] - y, corners[:, :, 0] - x)
        for (cx, cy), ends in doors:
            centre = math.atan2(cy - y, cx - x)
            door = [_wrap(math.atan2(py - y, px - x) - centre) for px, py in ends]
            relative = (body_angles - centre + math.pi) % (2 * math.pi) - math.pi
            keep |= (relative.min(axis=1) <= max(door)) & (relative.max(axis=1) >= min(door))
        return set(inside) | {int(b) for b in others[keep]}

    def _prepare_culling(self) -> None:
        """Per room: the bodies in or on it, its doors' ends, the bodies outside it."""
        scene = self.scene
        bodies = sorted(self._footprints)
        self._corners = np.zeros((max(bodies, default=0) + 1, 4, 2))
        for body in bodies:
            self._corners[body] = self._footprints[body].corners()
        self._room_sets: list[tuple[set[int], list[DoorEnds]]] = []
        self._outside: list[npt.NDArray[np.intp]] = []
        for room in scene.rooms:
            around = Rect(room.rect.cx, room.rect.cy, room.rect.sx + 2 * scene.wall_thickness,
                          room.rect.sy + 2 * scene.wall_thickness)
            inside = {b for b in bodies if rects_overlap(self._footprints[b], around)}
            doors = []
            for door in scene.doors:
                if room.rect.distance_to_point(*door.center) > scene.wall_thickness:
                    continue
                along_x = any(abs(door.center[1] - v) < 1e-6 for v in (room.min[1], room.max[1]))
                half = door.width / 2
                cx, cy = door.center
                ends = ([(cx - half, cy), (cx + half, cy)] if along_x
                        else [(cx, cy - half), (cx, cy + half)])
                doors.append((door.center, ends))
            self._room_sets.append((inside, doors))
            self._outside.append(np.array([b for b in bodies if b not in inside], dtype=np.intp))

    def _cull(self, x: float, y: float) -> None:
        visible = self._visible_bodies(x, y)
        wanted_parked = set() if visible is None else set(self._footprints) - visible
        for body in sorted(wanted_parked - self._parked):
            pybullet.resetBasePositionAndOrientation(body, PARKED, [0, 0, 0, 1],
                                                     physicsClientId=self._client)
        for body in sorted(self._parked - wanted_parked):
            position, orientation = self._homes[body]
            pybullet.resetBasePositionAndOrientation(body, position, orientation,
                                                     physicsClientId=self._client)
        self._parked = wanted_parked

    def render(self, x: float, y: float, yaw: float) -> Frame:
        """RGB, depth (16UC1 mm, 0 outside the valid range) and instance ids seen from a pose."""
        camera = self.camera
        if self.cull:
            self._cull(x, y)
        eye = [x, y, camera.height_m]
        down = camera.pitch_rad
        forward = [math.cos(yaw) * math.cos(down), math.sin(yaw) * math.cos(down), -math.sin(down)]
        up = [math.cos(yaw) * math.sin(down), math.sin(yaw) * math.sin(down), math.cos(down)]
        target = [eye[i] + forward[i] for i in range(3)]
        view = pybullet.computeViewMatrix(eye, target, up, physicsClientId=self._client)
        _, _, rgba, zbuffer, segmentation = pybullet.getCameraImage(
            camera.width, camera.height, view, self._projection,
            renderer=pybullet.ER_TINY_RENDERER, shadow=0,
            physicsClientId=self._client)
        shape = (camera.height, camera.width)
        rgb = np.ascontiguousarray(np.reshape(np.asarray(rgba, dtype=np.uint8),
                                              (*shape, 4))[:, :, :3])
        z = np.reshape(np.asarray(zbuffer, dtype=np.float64), shape)
        near, far = camera.near_m, camera.far_m
        depth = far * near / (far - (far - near) * z)
        depth[depth >= far * 0.9999] = np.inf  # cleared z-buffer: nothing within the far plane
        if camera.depth_noise:
            depth = kinect_noise(depth, self._rng)
        depth_mm = depth_to_millimetres(depth, near, far)
        seg = np.reshape(np.asarray(segmentation, dtype=np.int64), shape)
        body_ids = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        instances = self._lut[body_ids + 1]
        return Frame(rgb, depth_mm, instances)

    # --- life cycle ---------------------------------------------------------------------------

    def close(self) -> None:
        if self._client >= 0:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = -1

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def instance_table(instances: list[Instance]) -> dict[int, str]:
    return {i.instance_id: i.coco_class for i in instances}


__all__ = ["Frame", "Instance", "SimWorld", "instance_table"]
