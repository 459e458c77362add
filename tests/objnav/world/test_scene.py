from __future__ import annotations

from pathlib import Path

import pytest

from objnav.paths import datasets_dir
from objnav.world.errors import SceneError
from objnav.world.reachability import free_space
from objnav.world.scene import RoomType, dump_scene, load_scene, parse_scene
from tests.recorders.sim.scenes import ONE_ROOM, write

APARTMENT = datasets_dir() / "scenes" / "apartment.toml"


def test_default_apartment_matches_the_paper() -> None:
    scene = load_scene(APARTMENT)
    assert scene.bounds() == (0.0, 0.0, 7.0, 15.0)
    types = {room.type for room in scene.rooms}
    assert {RoomType.KITCHEN, RoomType.BEDROOM, RoomType.OFFICE} <= types
    classes = {cls for _, cls in scene.detectables()}
    assert len(classes) >= 20
    assert {"mouse", "keyboard", "laptop", "vase", "potted plant", "chair", "book", "cup",
            "wine glass", "bottle", "bowl", "sink", "oven", "refrigerator", "dining table",
            "bed", "teddy bear"} <= classes


@pytest.mark.parametrize("target", ["cup", "keyboard", "teddy bear", "mouse"])
def test_targets_are_reachable(target: str) -> None:
    scene = load_scene(APARTMENT)
    space = free_space(scene, 0.18)
    rects = [o.footprint for o in scene.objects if o.coco_class == target]
    assert rects
    assert int(space.regions.max()) == 1  # one connected free space
    assert all(space.regions_near(r, 1.0) == {1} for r in rects)


def test_objects_sit_where_people_put_them() -> None:
    scene = load_scene(APARTMENT)
    by_name = {o.name: o for o in scene.objects}
    assert by_name["teddy-bear"].on == "bed"
    assert by_name["keyboard"].on == by_name["laptop"].on == by_name["mouse"].on == "desk"
    # keyboard in front of the laptop (the desk is against the west wall), mouse beside it
    assert by_name["keyboard"].center[0] > by_name["laptop"].center[0]
    assert abs(by_name["mouse"].center[0] - by_name["keyboard"].center[0]) < 0.05


def test_round_trip_through_toml() -> None:
    scene = load_scene(APARTMENT)
    assert parse_scene(dump_scene(scene)) == scene


BROKEN = [
    ('class = "cup"', 'class = "cupp"', "unknown class 'cupp'"),
    ('center = [3.0, 2.0]\nsize = [0.1', 'center = [9.0, 2.0]\nsize = [0.1', "outside every room"),
    ('type = "office"', 'type = "garage"', "unknown room type 'garage'"),
    ('kind = "dining table"', 'kind = "throne"', "unknown furniture kind 'throne'"),
    ('size = [0.8, 0.8, 0.75]', 'size = [0.8, 0.8]', "'size' must be 3 numbers"),
    ('on = "table"', 'on = "sofa"', "stands on 'sofa'"),
]


@pytest.mark.parametrize(("old", "new", "message"), BROKEN)
def test_validation_errors_name_file_line_and_problem(tmp_path: Path, old: str, new: str,
                                                      message: str) -> None:
    assert old in ONE_ROOM
    path = write(tmp_path, ONE_ROOM.replace(old, new, 1))
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    text = str(caught.value)
    assert text.startswith(f"{path}:")
    assert message in text


def test_missing_field_overlap_and_door_errors(tmp_path: Path) -> None:
    path = write(tmp_path, ONE_ROOM.replace('center = [3.0, 2.0]\nsize = [0.8', 'size = [0.8'))
    with pytest.raises(SceneError, match=r"scene.toml:9: furniture\[0\] \(table\): missing 'center'"):
        load_scene(path)
    overlapping = ONE_ROOM + """
[[furniture]]
name = "desk"
kind = "desk"
center = [3.2, 2.2]
size = [1.0, 0.6, 0.75]
"""
    with pytest.raises(SceneError, match="overlaps furniture 'table'"):
        load_scene(write(tmp_path, overlapping, "overlap.toml"))
    door = ONE_ROOM + '\n[[doors]]\nname = "nowhere"\ncenter = [2.0, 2.0]\nwidth = 0.9\n'
    with pytest.raises(SceneError, match="lies in no wall"):
        load_scene(write(tmp_path, door, "door.toml"))
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(write(tmp_path, "[[rooms]\n", "bad.toml"))
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "missing.toml")


def test_walls_follow_rooms_with_door_openings() -> None:
    scene = load_scene(APARTMENT)
    walls = scene.walls()
    # The door at (5.0, 2.5) leaves a gap: no wall rectangle contains its centre.
    assert not any(w.rect.contains(5.0, 2.5) for w in walls)
    assert any(w.rect.contains(5.0, 1.0) for w in walls)


HUGE = [
    ("max = [4.0, 4.0]", "max = [7, 1e9]", "must be within ±1000 m"),
    ("max = [4.0, 4.0]", "max = [7, inf]", "must be finite numbers"),
    ("max = [4.0, 4.0]", "max = [7, nan]", "must be finite numbers"),
    ("max = [4.0, 4.0]", "max = [7, 900]", "spans 900 m along y (room 'room'); a scene spans "
                                           "at most 64 m"),
    ("size = [0.8, 0.8, 0.75]", "size = [0.8, 1e6, 0.75]", "at most 64 m"),
    ('name = "box"', 'name = "box"\nwall_height = 1e300', "beyond ±10"),
    ('name = "box"', 'name = "box"\nwall_thickness = -1', "must be positive"),
]


@pytest.mark.parametrize(("old", "new", "message"), HUGE)
def test_extents_and_numbers_are_bounded(tmp_path: Path, old: str, new: str, message: str) -> None:
    assert old in ONE_ROOM
    path = write(tmp_path, ONE_ROOM.replace(old, new, 1))
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    assert str(caught.value).startswith(f"{path}:") and message in str(caught.value)


def _crowded(objects: int, side: int) -> str:
    """One 60 m room with a row of desks and ``objects`` floor objects on a 0.5 m grid."""
    lines = ['name = "crowded"', "[[rooms]]", 'name = "hall"', 'type = "office"',
             "min = [0.0, 0.0]", "max = [60.0, 60.0]"]
    for i in range(90):
        lines += ["[[furniture]]", f'name = "desk-{i}"', 'kind = "desk"',
                  f"center = [{0.5 + 0.6 * i}, 58.0]", "size = [0.5, 0.5, 0.7]",
                  "[[objects]]", f'name = "cup-on-{i}"', 'class = "cup"', f'on = "desk-{i}"',
                  f"center = [{0.5 + 0.6 * i}, 58.0]", "size = [0.08, 0.08, 0.1]"]
    for n in range(objects):
        x, y = 0.5 + 0.5 * (n % side), 0.5 + 0.5 * (n // side)
        lines += ["[[objects]]", f'name = "o{n}"', 'class = "book"', f"center = [{x}, {y}]",
                  "size = [0.2, 0.2, 0.1]"]
    return "\n".join(lines) + "\n"


def test_ten_thousand_objects_validate_near_linearly(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    from objnav.world import geometry

    # Counted, not timed: each thing is tested against the few near it, not against all.
    tests = 0
    exact = geometry.rects_overlap

    def counted(a: geometry.Rect, b: geometry.Rect) -> bool:
        nonlocal tests
        tests += 1
        return exact(a, b)
    monkeypatch.setattr(geometry, "rects_overlap", counted)
    scene = load_scene(write(tmp_path, _crowded(10_000, 100)))
    assert len(scene.objects) == 10_090
    assert 0 < tests < 20 * len(scene.objects), tests  # all pairs: 5e7
    monkeypatch.setattr(geometry, "rects_overlap", exact)
    # And the index still finds the one clash among them, naming the first object hit.
    clash = _crowded(10_000, 100) + ('[[objects]]\nname = "late"\nclass = "book"\n'
                                     "center = [25.6, 25.5]\nsize = [0.2, 0.2, 0.1]\n")
    with pytest.raises(SceneError, match=r"late.*overlaps object 'o5050'"):
        load_scene(write(tmp_path, clash, "clash.toml"))
