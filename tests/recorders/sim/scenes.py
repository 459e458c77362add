"""Small scenes written on the spot for the simulator tests."""

from __future__ import annotations

from pathlib import Path

ONE_ROOM = """
name = "box"
[[rooms]]
name = "room"
type = "office"
min = [0.0, 0.0]
max = [4.0, 4.0]

[[furniture]]
name = "table"
kind = "dining table"
center = [3.0, 2.0]
size = [0.8, 0.8, 0.75]

[[objects]]
name = "cup"
class = "cup"
on = "table"
center = [3.0, 2.0]
size = [0.1, 0.1, 0.12]
shape = "cylinder"
color = [0.9, 0.1, 0.1]
"""

EMPTY_ROOM = """
name = "empty"
[[rooms]]
name = "room"
type = "office"
min = [0.0, 0.0]
max = [6.0, 4.0]
"""


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path
