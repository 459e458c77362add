"""Random apartments from placement rules: a corridor, rooms along it, furniture against walls,
objects where people put them. The same seed gives the same scene, byte for byte in TOML.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from objnav.world.errors import SceneError
from objnav.world.geometry import Rect, rects_overlap
from objnav.world.reachability import FreeSpace, free_space
from objnav.world.robot import RobotConfig
from objnav.world.scene import (
    Door,
    Furniture,
    Room,
    RoomType,
    Scene,
    SceneObject,
    Shape,
    dump_scene,
    parse_scene,
)

WALL = 0.1
DOOR_WIDTH = 0.9
DOOR_CLEARANCE = 1.0  # no furniture this close to a door's centre
ATTEMPTS = 60
FLOORS = {RoomType.KITCHEN: "tiles", RoomType.BATHROOM: "tiles", RoomType.BEDROOM: "carpet"}


@dataclass(frozen=True)
class Placed:
    """Furniture against a wall: ``front`` points into the room."""

    furniture: Furniture
    front: tuple[float, float]
    along: tuple[float, float]
    length: float
    depth: float

    def point(self, u: float, v: float) -> tuple[float, float]:
        """A point on top: u in [-0.5, 0.5] along the wall, v in [-0.5 back, 0.5 front]."""
        cx, cy = self.furniture.center
        return (round(cx + self.along[0] * u * self.length + self.front[0] * v * self.depth, 3),
                round(cy + self.along[1] * u * self.length + self.front[1] * v * self.depth, 3))

    def size(self, along: float, across: float, height: float) -> tuple[float, float, float]:
        """An object size given along the furniture's wall and across it."""
        if abs(self.along[0]) > 0.5:
            return (along, across, height)
        return (across, along, height)


class _RoomBuilder:
    def __init__(self, room: Room, doors: list[Door], rng: np.random.Generator) -> None:
        self.room, self.doors, self.rng = room, doors, rng
        self.furniture: list[Furniture] = []
        self.objects: list[SceneObject] = []
        self.names: dict[str, int] = {}

    def name(self, stem: str) -> str:
        self.names[stem] = self.names.get(stem, 0) + 1
        return f"{self.room.name}-{stem}-{self.names[stem]}"

    def _fits(self, rect: Rect) -> bool:
        margin = WALL / 2 + 0.01
        if not all(self.room.contains(x, y, margin) for x, y in rect.corners()):
            return False
        if any(rects_overlap(rect, Rect(f.center[0], f.center[1], f.size[0] + 0.3,
                                        f.size[1] + 0.3, f.yaw)) for f in self.furniture):
            return False
        if any(o.on == "" and rects_overlap(rect, o.footprint) for o in self.objects):
            return False
        return all(rect.distance_to_point(*d.center) >= DOOR_CLEARANCE for d in self.doors)

    def against_wall(self, kind: str, length: float, depth: float, height: float,
                     colour: tuple[float, float, float], texture: str = "wood") -> Placed | None:
        (x0, y0), (x1, y1) = self.room.min, self.room.max
        inset = WALL / 2 + 0.02
        for _ in range(ATTEMPTS):
            side = int(self.rng.integers(4))
            if side in (0, 1):  # south, north walls: length along x
                span = (x1 - x0) - 2 * inset - length
                if span <= 0:
                    continue
                cx = x0 + inset + length / 2 + float(self.rng.uniform(0, span))
                cy = y0 + inset + depth / 2 if side == 0 else y1 - inset - depth / 2
                size, front, along = (length, depth), (0.0, 1.0 if side == 0 else -1.0), (1.0, 0.0)
            else:  # west, east walls: length along y
                span = (y1 - y0) - 2 * inset - length
                if span <= 0:
                    continue
                cy = y0 + inset + length / 2 + float(self.rng.uniform(0, span))
                cx = x0 + inset + depth / 2 if side == 2 else x1 - inset - depth / 2
                size, front, along = (depth, length), (1.0 if side == 2 else -1.0, 0.0), (0.0, 1.0)
            rect = Rect(round(cx, 3), round(cy, 3), size[0], size[1])
            if self._fits(rect):
                furniture = Furniture(self.name(kind.replace(" ", "-")), kind,
                                      (rect.cx, rect.cy), (size[0], size[1], height), 0.0,
                                      colour, texture)
                self.furniture.append(furniture)
                return Placed(furniture, front, along, length, depth)
        return None

    def free_standing(self, kind: str, size: tuple[float, float, float],
                      colour: tuple[float, float, float], texture: str = "wood") -> Placed | None:
        (x0, y0), (x1, y1) = self.room.min, self.room.max
        for _ in range(ATTEMPTS):
            cx = float(self.rng.uniform(x0 + 1.0, x1 - 1.0)) if x1 - x0 > 2.0 else (x0 + x1) / 2
            cy = float(self.rng.uniform(y0 + 1.0, y1 - 1.0)) if y1 - y0 > 2.0 else (y0 + y1) / 2
            rect = Rect(round(cx, 3), round(cy, 3), size[0], size[1])
            if self._fits(rect):
                furniture = Furniture(self.name(kind.replace(" ", "-")), kind,
                                      (rect.cx, rect.cy), size, 0.0, colour, texture)
                self.furniture.append(furniture)
                return Placed(furniture, (0.0, 1.0), (1.0, 0.0), size[0], size[1])
        return None

    def beside(self, anchor: Placed, kind: str, size: tuple[float, float, float],
               colour: tuple[float, float, float], offset: float) -> Placed | None:
        """Free-standing furniture in front of ``anchor`` (a chair at a desk or table)."""
        cx, cy = anchor.point(0.0, 0.5)
        fx, fy = anchor.front
        x, y = round(cx + fx * (offset + size[1] / 2), 3), round(cy + fy * (offset + size[1] / 2), 3)
        rect = Rect(x, y, size[0], size[1])
        if not self._fits(rect):
            return None
        yaw = math.atan2(-fy, -fx) - math.pi / 2
        furniture = Furniture(self.name(kind.replace(" ", "-")), kind, (x, y), size,
                              round(yaw, 4), colour)
        self.furniture.append(furniture)
        return Placed(furniture, (-fx, -fy), anchor.along, size[0], size[1])

    def on(self, placed: Placed | None, coco: str, u: float, v: float,
           along: float, across: float, height: float, colour: tuple[float, float, float],
           shape: Shape = Shape.BOX, chance: float = 1.0) -> None:
        if placed is None or self.rng.random() > chance:
            return
        self.objects.append(SceneObject(self.name(coco.replace(" ", "-")), coco,
                                        placed.point(u, v), placed.size(along, across, height),
                                        shape, placed.furniture.name, 0.0, colour))

    def on_floor_corner(self, coco: str, size: tuple[float, float, float],
                        colour: tuple[float, float, float], shape: Shape = Shape.CYLINDER) -> None:
        (x0, y0), (x1, y1) = self.room.min, self.room.max
        inset = WALL / 2 + 0.05 + max(size[0], size[1]) / 2
        corners = [(x0 + inset, y0 + inset), (x1 - inset, y0 + inset), (x0 + inset, y1 - inset),
                   (x1 - inset, y1 - inset)]
        for k in self.rng.permutation(len(corners)):
            x, y = corners[int(k)]
            rect = Rect(round(x, 3), round(y, 3), size[0], size[1])
            if self._fits(rect):
                self.objects.append(SceneObject(self.name(coco.replace(" ", "-")), coco,
                                                (rect.cx, rect.cy), size, shape, "", 0.0, colour))
                return


def _furnish(builder: _RoomBuilder) -> None:
    rng = builder.rng
    kind = builder.room.type
    wood = (0.5, 0.34, 0.2)
    if kind is RoomType.KITCHEN:
        counter = builder.against_wall("counter", float(rng.uniform(2.2, 3.0)), 0.6, 0.9,
                                       (0.85, 0.85, 0.8), "marble")
        builder.on(counter, "sink", -0.15, 0.0, 0.6, 0.45, 0.12, (0.7, 0.72, 0.75))
        builder.on(counter, "bowl", 0.12, 0.0, 0.18, 0.18, 0.08, (0.8, 0.3, 0.2), Shape.CYLINDER)
        builder.on(counter, "bottle", 0.28, 0.1, 0.08, 0.08, 0.3, (0.1, 0.5, 0.2), Shape.CYLINDER)
        builder.on(counter, "microwave", 0.4, 0.0, 0.45, 0.35, 0.3, (0.2, 0.2, 0.22), chance=0.6)
        builder.on(counter, "toaster", -0.4, 0.0, 0.25, 0.18, 0.2, (0.7, 0.7, 0.7), chance=0.4)
        builder.against_wall("refrigerator", 0.7, 0.7, 1.8, (0.92, 0.92, 0.95), "metal")
        builder.against_wall("oven", 0.6, 0.6, 0.9, (0.25, 0.25, 0.28), "metal")
        table = builder.free_standing("dining table", (1.2, 0.8, 0.75), wood)
        builder.on(table, "cup", 0.25, 0.1, 0.09, 0.09, 0.11, (0.95, 0.95, 0.9), Shape.CYLINDER,
                   chance=0.8)
        builder.on(table, "wine glass", -0.25, -0.1, 0.08, 0.08, 0.2, (0.75, 0.85, 0.9),
                   Shape.CYLINDER, chance=0.6)
        builder.on(table, "bowl", 0.0, 0.0, 0.2, 0.2, 0.08, (0.95, 0.8, 0.3), Shape.CYLINDER,
                   chance=0.6)
        if table is not None:
            builder.beside(table, "chair", (0.45, 0.45, 0.5), (0.4, 0.25, 0.15), 0.05)
        builder.on_floor_corner("potted plant", (0.35, 0.35, 0.7), (0.2, 0.6, 0.2))
    elif kind is RoomType.OFFICE:
        desk = builder.against_wall("desk", float(rng.uniform(1.3, 1.7)), 0.7, 0.75, wood)
        builder.on(desk, "laptop", -0.15, -0.2, 0.34, 0.28, 0.22, (0.55, 0.55, 0.6))
        builder.on(desk, "keyboard", -0.1, 0.25, 0.44, 0.16, 0.03, (0.1, 0.1, 0.1))
        builder.on(desk, "mouse", 0.22, 0.25, 0.07, 0.11, 0.04, (0.2, 0.2, 0.25))
        builder.on(desk, "tv", 0.25, -0.35, 0.5, 0.1, 0.36, (0.05, 0.05, 0.08), chance=0.5)
        builder.on(desk, "cup", 0.42, 0.1, 0.09, 0.09, 0.11, (0.9, 0.9, 0.85), Shape.CYLINDER,
                   chance=0.5)
        builder.on(desk, "book", -0.42, 0.1, 0.16, 0.22, 0.05, (0.7, 0.15, 0.15), chance=0.5)
        if desk is not None:
            builder.beside(desk, "chair", (0.5, 0.5, 0.55), (0.15, 0.15, 0.18), 0.05)
        shelf = builder.against_wall("shelf", 1.2, 0.35, 1.2, (0.45, 0.3, 0.18))
        builder.on(shelf, "book", -0.35, 0.0, 0.18, 0.22, 0.26, (0.15, 0.3, 0.7))
        builder.on(shelf, "book", -0.15, 0.0, 0.16, 0.22, 0.24, (0.7, 0.6, 0.15))
        builder.on(shelf, "vase", 0.3, 0.0, 0.13, 0.13, 0.28, (0.3, 0.55, 0.75), Shape.CYLINDER,
                   chance=0.7)
        builder.on(shelf, "clock", 0.1, 0.2, 0.15, 0.06, 0.15, (0.9, 0.9, 0.9), chance=0.5)
        builder.on_floor_corner("potted plant", (0.4, 0.4, 0.85), (0.15, 0.55, 0.25))
    elif kind is RoomType.BEDROOM:
        bed = builder.against_wall("bed", 1.5, 2.0, 0.5, (0.8, 0.75, 0.9), "fabric")
        builder.on(bed, "teddy bear", 0.2, 0.0, 0.26, 0.22, 0.32, (0.6, 0.4, 0.2), chance=0.9)
        builder.on(bed, "remote", -0.25, 0.2, 0.05, 0.16, 0.025, (0.1, 0.1, 0.1), chance=0.3)
        stand = builder.against_wall("nightstand", 0.45, 0.45, 0.55, (0.5, 0.33, 0.2))
        builder.on(stand, "clock", -0.2, 0.0, 0.12, 0.07, 0.12, (0.85, 0.2, 0.2), chance=0.7)
        builder.on(stand, "book", 0.2, 0.0, 0.15, 0.2, 0.04, (0.2, 0.6, 0.4), chance=0.6)
        builder.against_wall("wardrobe", 1.2, 0.55, 2.0, (0.6, 0.45, 0.3))
        tv_stand = builder.against_wall("tv stand", 1.0, 0.4, 0.5, (0.3, 0.2, 0.15))
        builder.on(tv_stand, "tv", 0.0, 0.0, 0.9, 0.08, 0.55, (0.05, 0.05, 0.05), chance=0.6)
        builder.on_floor_corner("potted plant", (0.3, 0.3, 0.6), (0.25, 0.6, 0.2))
    elif kind is RoomType.LIVING_ROOM:
        couch = builder.against_wall("couch", 2.0, 0.9, 0.8, (0.3, 0.35, 0.5), "fabric")
        builder.on(couch, "remote", 0.3, 0.2, 0.05, 0.16, 0.025, (0.1, 0.1, 0.1), chance=0.5)
        builder.on(couch, "teddy bear", -0.35, 0.1, 0.26, 0.22, 0.32, (0.7, 0.5, 0.3), chance=0.2)
        tv_stand = builder.against_wall("tv stand", 1.2, 0.4, 0.5, (0.3, 0.2, 0.15))
        builder.on(tv_stand, "tv", 0.0, 0.0, 1.0, 0.08, 0.6, (0.05, 0.05, 0.05))
        table = builder.free_standing("coffee table", (1.0, 0.6, 0.45), wood)
        builder.on(table, "cup", 0.2, 0.0, 0.09, 0.09, 0.11, (0.9, 0.9, 0.85), Shape.CYLINDER,
                   chance=0.5)
        builder.on(table, "book", -0.2, 0.0, 0.2, 0.15, 0.04, (0.6, 0.2, 0.5), chance=0.6)
        builder.on(table, "vase", 0.0, 0.1, 0.13, 0.13, 0.3, (0.8, 0.5, 0.3), Shape.CYLINDER,
                   chance=0.4)
        builder.on_floor_corner("potted plant", (0.4, 0.4, 0.9), (0.15, 0.55, 0.25))
    elif kind is RoomType.DINING_ROOM:
        table = builder.free_standing("dining table", (1.6, 0.9, 0.75), wood)
        builder.on(table, "bowl", 0.0, 0.0, 0.22, 0.22, 0.08, (0.9, 0.9, 0.85), Shape.CYLINDER)
        builder.on(table, "wine glass", 0.3, 0.2, 0.08, 0.08, 0.2, (0.75, 0.85, 0.9),
                   Shape.CYLINDER)
        builder.on(table, "bottle", -0.3, 0.1, 0.08, 0.08, 0.3, (0.4, 0.1, 0.1), Shape.CYLINDER)
        if table is not None:
            builder.beside(table, "chair", (0.45, 0.45, 0.5), (0.4, 0.25, 0.15), 0.05)
        cabinet = builder.against_wall("cabinet", 1.2, 0.45, 0.9, (0.5, 0.35, 0.22))
        builder.on(cabinet, "vase", 0.2, 0.0, 0.14, 0.14, 0.3, (0.3, 0.5, 0.7), Shape.CYLINDER)
        builder.on_floor_corner("potted plant", (0.35, 0.35, 0.8), (0.2, 0.6, 0.2))
    elif kind is RoomType.BATHROOM:
        builder.against_wall("toilet", 0.4, 0.65, 0.75, (0.95, 0.95, 0.95), "marble")
        sink = builder.against_wall("sink", 0.6, 0.45, 0.85, (0.9, 0.9, 0.92), "marble")
        builder.on(sink, "toothbrush", 0.3, 0.3, 0.02, 0.15, 0.02, (0.2, 0.5, 0.9), chance=0.6)
        builder.against_wall("bathtub", 1.6, 0.75, 0.55, (0.95, 0.95, 0.97), "marble")


def _layout(rng: np.random.Generator) -> tuple[list[Room], list[Door]]:
    count = int(rng.integers(3, 6))
    types = [RoomType.KITCHEN, RoomType.OFFICE, RoomType.BEDROOM]
    extra = [RoomType.LIVING_ROOM, RoomType.DINING_ROOM, RoomType.BATHROOM, RoomType.OFFICE,
             RoomType.BEDROOM]
    types += [extra[int(i)] for i in rng.choice(len(extra), size=count - 3, replace=False)]
    order = [types[int(i)] for i in rng.permutation(len(types))]
    width = round(float(rng.uniform(4.0, 6.0)), 1)
    corridor = round(float(rng.uniform(1.6, 2.2)), 1)
    rooms: list[Room] = []
    doors: list[Door] = []
    y = 0.0
    for index, room_type in enumerate(order):
        length = round(float(rng.uniform(3.5, 5.5)), 1)
        name = f"{room_type.value.replace(' ', '-')}-{index + 1}"
        room = Room(name, room_type, (0.0, y), (width, round(y + length, 1)),
                    FLOORS.get(room_type, "wood"))
        rooms.append(room)
        door_y = round(float(rng.uniform(y + 0.8, y + length - 0.8)), 2)
        doors.append(Door(f"{name}-door", (width, door_y), DOOR_WIDTH))
        if index > 0 and rng.random() < 0.4:  # a door to the previous room as well
            door_x = round(float(rng.uniform(0.8, width - 0.8)), 2)
            doors.append(Door(f"{name}-inner-door", (door_x, y), DOOR_WIDTH))
        y = round(y + length, 1)
    rooms.append(Room("corridor", RoomType.CORRIDOR, (width, 0.0), (round(width + corridor, 1), y)))
    return rooms, doors


def _candidate(seed: int, attempt: int) -> Scene:
    rng = np.random.default_rng([seed, attempt])
    rooms, doors = _layout(rng)
    furniture: list[Furniture] = []
    objects: list[SceneObject] = []
    for room in rooms:
        if room.type is RoomType.CORRIDOR:
            continue
        near = [d for d in doors if room.rect.distance_to_point(*d.center) < 0.2]
        builder = _RoomBuilder(room, near, rng)
        _furnish(builder)
        furniture += builder.furniture
        objects += builder.objects
    return Scene(name=f"generated-{seed}", rooms=tuple(rooms), doors=tuple(doors),
                 furniture=tuple(furniture), objects=tuple(objects),
                 description=f"generated by objnav scene generate --seed {seed}")


def _all_rooms_reachable(scene: Scene, robot_radius: float = RobotConfig.radius_m) -> bool:
    """Every room reachable from every other and every detectable thing approachable within
    1 m, in the robot's free space (the test scenes passed before, so those that pass the next
    one too stay the same) and along paths as wide as the robot plus clearance, so that a robot
    can leave a start for any target."""
    space = free_space(scene, robot_radius)
    return _connected(scene, space) and _wide_connected(scene, space.passable())


def _wide_connected(scene: Scene, wide: FreeSpace) -> bool:
    """The largest region of ``wide`` has floor in every room and comes within 1 m of every
    detectable thing. Smaller regions are pockets (a corner behind furniture) entered through a
    gap narrower than that: no start is drawn there (``FreeSpace.leavable``), so they may be."""
    sizes = np.bincount(wide.regions.reshape(-1))
    if len(sizes) < 2:
        return False
    main = int(np.argmax(sizes[1:])) + 1
    if any(main not in wide.regions_near(room.rect, 0.0) for room in scene.rooms):
        return False
    footprints = [f.footprint for f in scene.furniture if f.coco_class]
    footprints += [o.footprint for o in scene.objects]
    return all(main in wide.regions_near(rect, 1.0) for rect in footprints)


def _connected(scene: Scene, space: FreeSpace) -> bool:
    labels: set[int] = set()
    for room in scene.rooms:
        (x0, y0), (x1, y1) = room.min, room.max
        r0, c0 = space.cell(x0, y0)
        r1, c1 = space.cell(x1, y1)
        region = space.regions[max(r0, 0):r1, max(c0, 0):c1]
        present = set(np.unique(region[region > 0]).tolist())
        if not present:
            return False
        labels |= present
    # One region for all rooms, and every detectable object approachable within 1 m.
    if len(labels) != 1:
        return False
    for f in scene.furniture:
        if f.coco_class and not space.regions_near(f.footprint, 1.0):
            return False
    return all(space.regions_near(o.footprint, 1.0) for o in scene.objects)


def generate_scene(seed: int, max_attempts: int = 50) -> Scene:
    """A valid apartment with every room reachable at the robot's width plus clearance;
    deterministic in ``seed``."""
    for attempt in range(max_attempts):
        scene = _candidate(seed, attempt)
        try:
            checked = parse_scene(dump_scene(scene))
        except SceneError:
            continue
        if _all_rooms_reachable(checked):
            return replace(checked, source=None)
    raise SceneError(f"seed {seed}: no valid apartment in {max_attempts} attempts")
