from __future__ import annotations

from pathlib import Path

import pytest

from objnav.cli.main import main
from recorders.sim.generator import generate_scene
from recorders.sim.reachability import free_space
from recorders.sim.scene import RoomType, dump_scene, load_scene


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
