"""Scene files: an apartment as rooms, doors, furniture and objects, in TOML.

Walls are not listed: they follow the rooms' outlines (shared edges become one wall), with an
opening at every door. Furniture is solid; objects stand on furniture (``on = "desk"``) or on
the floor, where they are solid too. Everything that has a COCO class is detectable.
"""

from __future__ import annotations

import bisect
import math
import tomllib
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from objnav.coco import is_coco_class
from objnav.paths import datasets_dir
from objnav.world.errors import SceneError
from objnav.world.geometry import Rect, RectIndex

DEFAULT_WALL_HEIGHT = 2.5
DEFAULT_WALL_THICKNESS = 0.1
# What a scene may span: the simulator rasterises it (free space, maps) at a few centimetres,
# so a scene must stay the size of a building, never a continent.
MAX_COORDINATE_M = 1000.0
MAX_SCENE_EXTENT_M = 64.0
MAX_WALL_HEIGHT_M = 10.0
MAX_WALL_THICKNESS_M = 1.0
MAX_SCENE_FILE_BYTES = 64 * 1024**2
# Cells of the spatial indexes validation uses (about the size of furniture, and of rooms).
THING_CELL_M = 0.5
ROOM_CELL_M = 4.0


class RoomType(StrEnum):
    KITCHEN = "kitchen"
    BEDROOM = "bedroom"
    OFFICE = "office"
    LIVING_ROOM = "living room"
    DINING_ROOM = "dining room"
    BATHROOM = "bathroom"
    CORRIDOR = "corridor"


class Shape(StrEnum):
    BOX = "box"
    CYLINDER = "cylinder"
    SPHERE = "sphere"


# Furniture kinds that are not COCO classes (so never detected).
PLAIN_FURNITURE = ("desk", "counter", "shelf", "cabinet", "nightstand", "tv stand", "wardrobe",
                   "coffee table", "bathtub")


@dataclass(frozen=True)
class Room:
    name: str
    type: RoomType
    min: tuple[float, float]
    max: tuple[float, float]
    floor: str = "wood"

    @property
    def rect(self) -> Rect:
        return Rect((self.min[0] + self.max[0]) / 2, (self.min[1] + self.max[1]) / 2,
                    self.max[0] - self.min[0], self.max[1] - self.min[1])

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.min[0] + margin <= x <= self.max[0] - margin
                and self.min[1] + margin <= y <= self.max[1] - margin)


@dataclass(frozen=True)
class Door:
    name: str
    center: tuple[float, float]
    width: float


@dataclass(frozen=True)
class Furniture:
    name: str
    kind: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    color: tuple[float, float, float] = (0.6, 0.45, 0.3)
    texture: str = "wood"

    @property
    def coco_class(self) -> str | None:
        return self.kind if is_coco_class(self.kind) else None

    @property
    def footprint(self) -> Rect:
        return Rect(self.center[0], self.center[1], self.size[0], self.size[1], self.yaw)

    @property
    def height(self) -> float:
        return self.size[2]


@dataclass(frozen=True)
class SceneObject:
    name: str
    coco_class: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    shape: Shape = Shape.BOX
    on: str = ""
    yaw: float = 0.0
    color: tuple[float, float, float] = (0.8, 0.8, 0.8)

    @property
    def footprint(self) -> Rect:
        return Rect(self.center[0], self.center[1], self.size[0], self.size[1], self.yaw)


@dataclass(frozen=True)
class Wall:
    rect: Rect
    height: float


@dataclass(frozen=True)
class Scene:
    name: str
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...] = ()
    furniture: tuple[Furniture, ...] = ()
    objects: tuple[SceneObject, ...] = ()
    wall_height: float = DEFAULT_WALL_HEIGHT
    wall_thickness: float = DEFAULT_WALL_THICKNESS
    description: str = ""
    source: Path | None = field(default=None, compare=False)

    def furniture_named(self, name: str) -> Furniture | None:
        return next((f for f in self.furniture if f.name == name), None)

    def room_at(self, x: float, y: float) -> Room | None:
        return next((r for r in self.rooms if r.contains(x, y)), None)

    def bounds(self) -> tuple[float, float, float, float]:
        return (min(r.min[0] for r in self.rooms), min(r.min[1] for r in self.rooms),
                max(r.max[0] for r in self.rooms), max(r.max[1] for r in self.rooms))

    def object_base_height(self, obj: SceneObject) -> float:
        support = self.furniture_named(obj.on) if obj.on else None
        return support.height if support else 0.0

    def detectables(self) -> list[tuple[str, str]]:
        """(name, COCO class) of every detectable thing, in file order."""
        found = [(f.name, c) for f in self.furniture if (c := f.coco_class) is not None]
        return found + [(o.name, o.coco_class) for o in self.objects]

    def instance_classes(self) -> dict[int, str]:
        """Instance id -> COCO class: ids count detectables from 1 in scene-file order (0 is
        background), as the simulator labels them, so a log's scene alone gives the table."""
        return {i + 1: cls for i, (_, cls) in enumerate(self.detectables())}

    def walls(self) -> list[Wall]:
        return build_walls(self)

    def obstacles(self) -> list[Rect]:
        """Footprints the robot cannot enter: walls, furniture, objects on the floor."""
        rects = [w.rect for w in self.walls()]
        rects += [f.footprint for f in self.furniture]
        rects += [o.footprint for o in self.objects if not o.on]
        return rects


# --- walls from rooms ---------------------------------------------------------------------------

def _merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1] + 1e-9:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _subtract(intervals: list[tuple[float, float]],
              holes: list[tuple[float, float]]) -> list[tuple[float, float]]:
    result = intervals
    for h_lo, h_hi in holes:
        cut: list[tuple[float, float]] = []
        for lo, hi in result:
            if h_hi <= lo or h_lo >= hi:
                cut.append((lo, hi))
                continue
            if h_lo > lo:
                cut.append((lo, h_lo))
            if h_hi < hi:
                cut.append((h_hi, hi))
        result = cut
    return [(lo, hi) for lo, hi in result if hi - lo > 1e-6]


def wall_lines(scene: Scene) -> dict[tuple[str, float], list[tuple[float, float]]]:
    """Room edges merged per line: ("x", x) -> intervals of y; ("y", y) -> intervals of x."""
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for room in scene.rooms:
        (x0, y0), (x1, y1) = room.min, room.max
        for key, interval in ((("y", round(y0, 6)), (x0, x1)), (("y", round(y1, 6)), (x0, x1)),
                              (("x", round(x0, 6)), (y0, y1)), (("x", round(x1, 6)), (y0, y1))):
            lines.setdefault(key, []).append(interval)
    return {key: _merge(v) for key, v in sorted(lines.items())}


Lines = dict[tuple[str, float], list[tuple[float, float]]]


def door_line(scene: Scene, door: Door, lines: Lines | None = None,
              keys: list[tuple[str, float]] | None = None) -> tuple[str, float] | None:
    """The wall line a door lies on, or None (``lines`` and their sorted ``keys``, when given,
    are ``wall_lines(scene)``: found by bisection, not by a pass over every line)."""
    if lines is None or keys is None:
        lines = wall_lines(scene)
        keys = list(lines)
    tolerance = scene.wall_thickness / 2 + 1e-6
    for axis in ("x", "y"):
        along = door.center[1] if axis == "x" else door.center[0]
        across = door.center[0] if axis == "x" else door.center[1]
        first = bisect.bisect_left(keys, (axis, across - tolerance))
        for key in keys[first:bisect.bisect_right(keys, (axis, across + tolerance))]:
            if any(lo + door.width / 2 - 1e-6 <= along <= hi - door.width / 2 + 1e-6
                   for lo, hi in lines[key]):
                return key
    return None


def build_walls(scene: Scene) -> list[Wall]:
    t = scene.wall_thickness
    holes: dict[tuple[str, float], list[tuple[float, float]]] = {}
    lines = wall_lines(scene)
    keys = list(lines)
    for door in scene.doors:
        line = door_line(scene, door, lines, keys)
        if line is not None:
            along = door.center[1] if line[0] == "x" else door.center[0]
            holes.setdefault(line, []).append((along - door.width / 2, along + door.width / 2))
    walls = []
    for (axis, value), intervals in lines.items():
        for lo, hi in _subtract(intervals, sorted(holes.get((axis, value), []))):
            # Extend by half a thickness so that corners close.
            lo_e, hi_e = lo - t / 2, hi + t / 2
            if axis == "x":
                rect = Rect(value, (lo_e + hi_e) / 2, t, hi_e - lo_e)
            else:
                rect = Rect((lo_e + hi_e) / 2, value, hi_e - lo_e, t)
            walls.append(Wall(rect, scene.wall_height))
    return walls


# --- loading and validation ---------------------------------------------------------------------

class _Table:
    """One TOML table with where it is, for errors that name the file and line."""

    def __init__(self, path: Path, kind: str, index: int, data: dict[str, Any], line: int) -> None:
        self.path, self.kind, self.index, self.data, self.line = path, kind, index, data, line

    @property
    def label(self) -> str:
        name = self.data.get("name") or self.data.get("class") or ""
        return f"{self.kind}[{self.index}]" + (f" ({name})" if name else "")

    def error(self, message: str) -> SceneError:
        return SceneError(f"{self.path}:{self.line}: {self.label}: {message}")

    def require(self, key: str) -> Any:
        if key not in self.data:
            raise self.error(f"missing {key!r}")
        return self.data[key]

    def text(self, key: str, default: str | None = None) -> str:
        value = self.require(key) if default is None else self.data.get(key, default)
        if not isinstance(value, str):
            raise self.error(f"{key!r} must be a string, got {value!r}")
        return value

    def number(self, key: str, default: float | None = None,
               limit: float = MAX_COORDINATE_M) -> float:
        value = self.require(key) if default is None else self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.error(f"{key!r} must be a finite number, got {value!r}")
        if abs(value) > limit:
            raise self.error(f"{key!r} is {value!r}, beyond ±{limit:g}")
        return float(value)

    def vector(self, key: str, length: int, default: tuple[float, ...] | None = None,
               positive: bool = False) -> tuple[float, ...]:
        """``length`` finite numbers: coordinates within ±MAX_COORDINATE_M, or (``positive``)
        sizes in (0, MAX_SCENE_EXTENT_M]."""
        value = self.require(key) if default is None else self.data.get(key, default)
        if (not isinstance(value, list | tuple) or len(value) != length
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
            raise self.error(f"{key!r} must be {length} numbers, got {value!r}")
        if not all(math.isfinite(v) for v in value):
            raise self.error(f"{key!r} must be finite numbers, got {list(value)}")
        if positive and not all(0 < v <= MAX_SCENE_EXTENT_M for v in value):
            raise self.error(f"{key!r} must be positive and at most {MAX_SCENE_EXTENT_M:g} m, "
                             f"got {list(value)}")
        if not positive and any(abs(v) > MAX_COORDINATE_M for v in value):
            raise self.error(f"{key!r} must be within ±{MAX_COORDINATE_M:g} m, got {list(value)}")
        return tuple(float(v) for v in value)

    def check_keys(self, allowed: set[str]) -> None:
        unknown = sorted(set(self.data) - allowed)
        if unknown:
            raise self.error(f"unknown field {unknown[0]!r} (known: {', '.join(sorted(allowed))})")


def _header_lines(text: str, kind: str) -> list[int]:
    header = f"[[{kind}]]"
    return [n for n, line in enumerate(text.splitlines(), 1) if line.strip() == header]


def _tables(path: Path, text: str, document: dict[str, Any], kind: str) -> list[_Table]:
    entries = document.get(kind, [])
    if not isinstance(entries, list):
        raise SceneError(f"{path}: {kind!r} must be an array of tables ([[{kind}]])")
    lines = _header_lines(text, kind)
    return [_Table(path, kind, i, entry, lines[i] if i < len(lines) else 1)
            for i, entry in enumerate(entries)]


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file; every problem is a SceneError naming file and line."""
    file = Path(path)
    try:
        if file.exists() and not file.is_file():
            raise SceneError(f"{file}: not a scene file (a directory, device or pipe)")
        if file.exists() and file.stat().st_size > MAX_SCENE_FILE_BYTES:
            raise SceneError(f"{file}: {file.stat().st_size} bytes; a scene file has at most "
                             f"{MAX_SCENE_FILE_BYTES // 1024**2} MiB")
        text = file.read_text("utf-8")
    except FileNotFoundError:
        raise SceneError(f"{file}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(f"{file}: cannot read: {err}") from None
    return parse_scene(text, file)


def parse_scene(text: str, path: Path = Path("<scene>")) -> Scene:
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from None
    known_top = {"name", "description", "wall_height", "wall_thickness", "rooms", "doors",
                 "furniture", "objects"}
    unknown = sorted(set(document) - known_top)
    if unknown:
        raise SceneError(f"{path}: unknown top-level field {unknown[0]!r}")
    top = _Table(path, "scene", 0, document, 1)
    rooms = tuple(_room(t) for t in _tables(path, text, document, "rooms"))
    if not rooms:
        raise SceneError(f"{path}: a scene needs at least one [[rooms]] table")
    _check_extent(path, rooms)
    wall_height = top.number("wall_height", default=DEFAULT_WALL_HEIGHT, limit=MAX_WALL_HEIGHT_M)
    wall_thickness = top.number("wall_thickness", default=DEFAULT_WALL_THICKNESS,
                                limit=MAX_WALL_THICKNESS_M)
    if wall_height <= 0 or wall_thickness <= 0:
        raise SceneError(f"{path}: wall_height and wall_thickness must be positive, got "
                         f"{wall_height:g} and {wall_thickness:g}")
    scene = Scene(
        name=top.text("name", default=path.stem),
        description=top.text("description", default=""),
        wall_height=wall_height,
        wall_thickness=wall_thickness,
        rooms=rooms,
        doors=tuple(_door(t) for t in _tables(path, text, document, "doors")),
        furniture=tuple(_furniture(t) for t in _tables(path, text, document, "furniture")),
        objects=tuple(_object(t) for t in _tables(path, text, document, "objects")),
        source=path,
    )
    validate(scene, {kind: _tables(path, text, document, kind)
                     for kind in ("rooms", "doors", "furniture", "objects")})
    return scene


def _check_extent(path: Path, rooms: tuple[Room, ...]) -> None:
    for axis, name in ((0, "x"), (1, "y")):
        low = min(rooms, key=lambda r: r.min[axis])
        high = max(rooms, key=lambda r: r.max[axis])
        span = high.max[axis] - low.min[axis]
        if span > MAX_SCENE_EXTENT_M:
            between = (f"room {low.name!r}" if low is high
                       else f"rooms {low.name!r} to {high.name!r}")
            raise SceneError(f"{path}: the scene spans {span:g} m along {name} ({between}); "
                             f"a scene spans at most {MAX_SCENE_EXTENT_M:g} m")


def _room(t: _Table) -> Room:
    t.check_keys({"name", "type", "min", "max", "floor"})
    kind = t.text("type")
    try:
        room_type = RoomType(kind)
    except ValueError:
        raise t.error(f"unknown room type {kind!r} (known: "
                      f"{', '.join(r.value for r in RoomType)})") from None
    lo, hi = t.vector("min", 2), t.vector("max", 2)
    if hi[0] <= lo[0] or hi[1] <= lo[1]:
        raise t.error(f"max {list(hi)} must exceed min {list(lo)}")
    return Room(t.text("name"), room_type, (lo[0], lo[1]), (hi[0], hi[1]),
                t.text("floor", default="wood"))


def _door(t: _Table) -> Door:
    t.check_keys({"name", "center", "width"})
    center = t.vector("center", 2)
    width = t.number("width", default=0.9, limit=MAX_SCENE_EXTENT_M)
    if width <= 0:
        raise t.error(f"width must be positive, got {width}")
    return Door(t.text("name", default=f"door-{t.index}"), (center[0], center[1]), width)


def _colour(t: _Table, default: tuple[float, float, float]) -> tuple[float, float, float]:
    rgb = t.vector("color", 3, default=default)
    if any(not 0 <= v <= 1 for v in rgb):
        raise t.error(f"color must be three numbers in 0..1, got {list(rgb)}")
    return (rgb[0], rgb[1], rgb[2])


def _furniture(t: _Table) -> Furniture:
    t.check_keys({"name", "kind", "center", "size", "yaw", "color", "texture"})
    kind = t.text("kind")
    if kind not in PLAIN_FURNITURE and not is_coco_class(kind):
        raise t.error(f"unknown furniture kind {kind!r} (a COCO class or one of "
                      f"{', '.join(PLAIN_FURNITURE)})")
    center = t.vector("center", 2)
    size = t.vector("size", 3, positive=True)
    return Furniture(t.text("name"), kind, (center[0], center[1]), (size[0], size[1], size[2]),
                     t.number("yaw", default=0.0), _colour(t, (0.6, 0.45, 0.3)),
                     t.text("texture", default="wood"))


def _object(t: _Table) -> SceneObject:
    t.check_keys({"name", "class", "center", "size", "shape", "on", "yaw", "color"})
    coco = t.text("class")
    if not is_coco_class(coco):
        raise t.error(f"unknown class {coco!r} (not a COCO class name)")
    shape_name = t.text("shape", default="box")
    try:
        shape = Shape(shape_name)
    except ValueError:
        raise t.error(f"unknown shape {shape_name!r} (box, cylinder, sphere)") from None
    center = t.vector("center", 2)
    size = t.vector("size", 3, positive=True)
    return SceneObject(t.text("name", default=f"{coco}-{t.index}"), coco, (center[0], center[1]),
                       (size[0], size[1], size[2]), shape, t.text("on", default=""),
                       t.number("yaw", default=0.0), _colour(t, (0.8, 0.8, 0.8)))


def validate(scene: Scene, tables: dict[str, list[_Table]]) -> None:
    """Names unique, rooms apart, doors in walls, things in rooms and apart. Each check asks a
    spatial index for the few things near one, so a scene of n things validates in about
    n log n, not n squared."""
    names: dict[str, _Table] = {}
    for kind in ("rooms", "doors", "furniture", "objects"):
        for table, item in zip(tables[kind], getattr(scene, kind), strict=True):
            if item.name in names:
                raise table.error(f"name {item.name!r} is used twice (also {names[item.name].label})")
            names[item.name] = table
    rooms: RectIndex[Room] = RectIndex(ROOM_CELL_M)
    for table, room in zip(tables["rooms"], scene.rooms, strict=True):
        other_rooms = rooms.overlapping(room.rect)
        if other_rooms:
            raise table.error(f"overlaps room {other_rooms[0].name!r}")
        rooms.add(room.rect, room)
    lines = wall_lines(scene)
    keys = list(lines)
    for table, door in zip(tables["doors"], scene.doors, strict=True):
        if door_line(scene, door, lines, keys) is None:
            raise table.error(f"at {list(door.center)} lies in no wall (or is wider than it)")
    walls: RectIndex[Wall] = RectIndex(THING_CELL_M)
    for wall in scene.walls():
        walls.add(wall.rect, wall)
    margin = scene.wall_thickness / 2
    furniture: RectIndex[Furniture] = RectIndex(THING_CELL_M)
    by_name: dict[str, Furniture] = {}
    for table, item in zip(tables["furniture"], scene.furniture, strict=True):
        footprint = item.footprint
        corners = footprint.corners()
        if not any(all(room.contains(x, y, margin - 1e-6) for x, y in corners)
                   for _, room in rooms.near(footprint.bounds())):
            raise table.error("is not inside one room (or crosses a wall)")
        other_furniture = furniture.overlapping(footprint)
        if other_furniture:
            raise table.error(f"overlaps furniture {other_furniture[0].name!r}")
        if walls.overlapping(footprint):
            raise table.error("overlaps a wall")
        furniture.add(footprint, item)
        by_name.setdefault(item.name, item)
    floor: RectIndex[SceneObject] = RectIndex(THING_CELL_M)
    for table, obj in zip(tables["objects"], scene.objects, strict=True):
        x, y = obj.center
        if not any(room.contains(x, y) for _, room in rooms.near((x, y, x, y))):
            raise table.error(f"at {list(obj.center)} is outside every room")
        if obj.on:
            support = by_name.get(obj.on)
            if support is None:
                raise table.error(f"stands on {obj.on!r}, which is no furniture of this scene")
            if not support.footprint.contains(*obj.center):
                raise table.error(f"is not on {obj.on!r}: {list(obj.center)} is off its top")
            continue
        footprint = obj.footprint
        under = furniture.overlapping(footprint)
        if under:
            name = under[0].name
            raise table.error(f"on the floor overlaps furniture {name!r} "
                              f"(set on = {name!r} to put it on top)")
        other_objects = floor.overlapping(footprint)
        if other_objects:
            raise table.error(f"overlaps object {other_objects[0].name!r}")
        if walls.overlapping(footprint):
            raise table.error("overlaps a wall")
        floor.add(footprint, obj)


# --- writing ------------------------------------------------------------------------------------

def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(round(value, 4))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def dump_scene(scene: Scene) -> str:
    """The scene as TOML that ``parse_scene`` reads back to an equal scene."""
    lines = [f"name = {_toml_value(scene.name)}"]
    if scene.description:
        lines.append(f"description = {_toml_value(scene.description)}")
    lines += [f"wall_height = {_toml_value(scene.wall_height)}",
              f"wall_thickness = {_toml_value(scene.wall_thickness)}"]
    for room in scene.rooms:
        lines += ["", "[[rooms]]", f"name = {_toml_value(room.name)}",
                  f"type = {_toml_value(room.type.value)}", f"min = {_toml_value(room.min)}",
                  f"max = {_toml_value(room.max)}", f"floor = {_toml_value(room.floor)}"]
    for door in scene.doors:
        lines += ["", "[[doors]]", f"name = {_toml_value(door.name)}",
                  f"center = {_toml_value(door.center)}", f"width = {_toml_value(door.width)}"]
    for f in scene.furniture:
        lines += ["", "[[furniture]]", f"name = {_toml_value(f.name)}",
                  f"kind = {_toml_value(f.kind)}", f"center = {_toml_value(f.center)}",
                  f"size = {_toml_value(f.size)}", f"yaw = {_toml_value(f.yaw)}",
                  f"color = {_toml_value(f.color)}", f"texture = {_toml_value(f.texture)}"]
    for o in scene.objects:
        lines += ["", "[[objects]]", f"name = {_toml_value(o.name)}",
                  f"class = {_toml_value(o.coco_class)}", f"center = {_toml_value(o.center)}",
                  f"size = {_toml_value(o.size)}", f"shape = {_toml_value(o.shape.value)}"]
        if o.on:
            lines.append(f"on = {_toml_value(o.on)}")
        lines += [f"yaw = {_toml_value(o.yaw)}", f"color = {_toml_value(o.color)}"]
    return "\n".join(lines) + "\n"


def resolve_scene(scene: str) -> Path:
    """A scene name from datasets/scenes, or a path to a scene file."""
    candidate = Path(scene)
    if candidate.suffix == ".toml" or candidate.exists():
        return candidate
    named = datasets_dir() / "scenes" / f"{scene}.toml"
    if not named.exists():
        known = sorted(p.stem for p in (datasets_dir() / "scenes").glob("*.toml"))
        raise SceneError(f"{scene}: no such scene (known: {', '.join(known)}; or give a path)")
    return named
