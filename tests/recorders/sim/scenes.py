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

KITCHENETTE = """
name = "kitchenette"
[[rooms]]
name = "room"
type = "kitchen"
min = [0.0, 0.0]
max = [4.0, 4.0]

[[furniture]]
name = "table"
kind = "dining table"
center = [2.0, 2.0]
size = [1.0, 0.8, 0.75]

[[furniture]]
name = "chair"
kind = "chair"
center = [2.0, 1.2]
size = [0.45, 0.45, 0.5]

[[objects]]
name = "cup"
class = "cup"
on = "table"
center = [1.8, 2.0]
size = [0.1, 0.1, 0.12]
shape = "cylinder"

[[objects]]
name = "bowl"
class = "bowl"
on = "table"
center = [2.2, 2.1]
size = [0.2, 0.2, 0.08]
shape = "cylinder"

[[objects]]
name = "bottle"
class = "bottle"
on = "table"
center = [2.0, 2.25]
size = [0.08, 0.08, 0.3]
shape = "cylinder"
"""
