from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from objnav.cli.main import main
from objnav.world.reachability import free_space
from objnav.world.scene import RoomType, dump_scene, load_scene
from recorders.sim.generator import _all_rooms_reachable, generate_scene
from tests.objnav.world.test_reachability import POCKET
from tests.recorders.sim.scenes import write


def test_same_seed_same_bytes() -> None:
    assert dump_scene(generate_scene(11)) == dump_scene(generate_scene(11))
    assert dump_scene(generate_scene(11)) != dump_scene(generate_scene(12))


@pytest.mark.parametrize("seed", range(8))
def test_generated_scenes_validate_and_connect(tmp_path: Path, seed: int) -> None:
    path = tmp_path / "g.toml"
    path.write_text(dump_scene(generate_scene(seed)))
    scene = load_scene(path)
    assert {RoomType.KITCHEN, RoomType.OFFICE, RoomType.BEDROOM} <= {r.type for r in scene.rooms}
    space = free_space(scene, 0.18)
    assert int(space.regions.max()) == 1
    for room in scene.rooms:  # every room has free space, all of it one region
        assert space.regions_near(room.rect, 0.0) == {1}
    # At the width of the robot plus clearance, one region has floor in every room and comes
    # within 1 m of every detectable thing (what is left are pockets behind furniture).
    wide = space.passable()
    sizes = np.bincount(wide.regions.reshape(-1))
    main = int(np.argmax(sizes[1:])) + 1
    assert all(main in wide.regions_near(room.rect, 0.0) for room in scene.rooms)
    rects = [f.footprint for f in scene.furniture if f.coco_class]
    assert all(main in wide.regions_near(r, 1.0) for r in rects + [o.footprint for o in scene.objects])


def test_a_target_behind_a_gap_narrower_than_a_path_is_rejected(tmp_path: Path) -> None:
    assert _all_rooms_reachable(load_scene(write(tmp_path, POCKET, "open.toml")))
    # A teddy bear on the floor deep in the pocket, shelves beside it: the robot's footprint
    # fits through the gap, a path with clearance does not, and no other way comes within 1 m.
    hidden = POCKET + """
[[furniture]]
name = "low-shelf"
kind = "shelf"
center = [0.75, 0.5]
size = [1.4, 0.9, 1.2]

[[furniture]]
name = "high-shelf"
kind = "shelf"
center = [0.75, 3.275]
size = [1.4, 1.25, 1.2]

[[objects]]
name = "bear"
class = "teddy bear"
center = [0.3, 1.8]
size = [0.2, 0.2, 0.3]
"""
    scene = load_scene(write(tmp_path, hidden, "hidden.toml"))
    assert int(free_space(scene, 0.18).regions.max()) == 1
    assert not _all_rooms_reachable(scene)


def test_scenes_that_pass_the_width_test_are_unchanged() -> None:
    # Digests of scenes generated before the width test: 3000 and 3001 are the README's
    # generated:2; 3003 had a microwave and a bottle reachable only through a narrow gap.
    import hashlib

    def digest(seed: int) -> str:
        return hashlib.sha256(dump_scene(generate_scene(seed)).encode()).hexdigest()[:16]

    assert digest(3000) == "13348a6f0c70649f"
    assert digest(3001) == "5d68165961a9063f"
    assert digest(3003) != "a1888b581176e554"


def test_scenes_vary() -> None:
    layouts = {tuple((r.type, r.max) for r in generate_scene(s).rooms) for s in range(6)}
    assert len(layouts) == 6


def test_cli_generate_refuses_to_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.toml"
    assert main(["scene", "generate", "--seed", "2", "-o", str(out)]) == 0
    first = out.read_bytes()
    assert main(["scene", "generate", "--seed", "3", "-o", str(out)]) == 1
    assert "exists" in capsys.readouterr().err
    assert out.read_bytes() == first
    assert main(["scene", "check", str(out)]) == 0
