"""A Foxglove layout file (such as ``datasets/foxglove/objnav.json``): its panels, where its split
tree places each one, and the settings each panel was given.

Foxglove lays panels out as a react-mosaic tree: a leaf is a panel id (``KIND!NAME``); a node
splits its area in two, ``row`` into ``first`` on the left and ``second`` on the right,
``column`` into ``first`` above and ``second`` below, ``splitPercentage`` (50 unless given) of it
going to ``first``. A panel's settings are ``configById[id]``; its title the
``foxglovePanelTitle`` there, else its id.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from replay.errors import ReplayError

TITLE_KEY = "foxglovePanelTitle"


class LayoutError(ReplayError):
    """A layout file that cannot be read or is no Foxglove layout."""


class PanelKind(StrEnum):
    """The panel types objnav draws (the part of a panel id before ``!``)."""

    IMAGE = "Image"
    THREE_D = "3D"
    RAW_MESSAGES = "RawMessages"
    PLOT = "Plot"


class Split(StrEnum):
    ROW = "row"  # side by side
    COLUMN = "column"  # one above the other


@dataclass(frozen=True)
class Rect:
    """An area in fractions of the whole layout, (0, 0) at the bottom left as matplotlib has it."""

    left: float
    bottom: float
    width: float
    height: float


@dataclass(frozen=True)
class Panel:
    panel_id: str
    kind: str  # a PanelKind value, or a panel type objnav does not draw
    title: str
    settings: Mapping[str, Any]
    rect: Rect


def load_layout(path: Path) -> tuple[Panel, ...]:
    """The panels of the layout at ``path``, in the order the split tree lists them."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LayoutError(f"{path}: no such layout file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise LayoutError(f"{path}: cannot read the layout: "
                          f"{getattr(err, 'strerror', None) or err}") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as err:
        raise LayoutError(f"{path}: not JSON ({err.msg} at line {err.lineno})") from None
    if not isinstance(document, dict) or "layout" not in document:
        raise LayoutError(f"{path}: not a Foxglove layout (no 'layout' tree of panels)")
    configs = document.get("configById", {})
    if not isinstance(configs, dict):
        raise LayoutError(f"{path}: not a Foxglove layout ('configById' is not an object)")
    panels: list[Panel] = []
    _place(path, document["layout"], Rect(0.0, 0.0, 1.0, 1.0), configs, panels)
    return tuple(panels)


def _place(path: Path, node: Any, area: Rect, configs: Mapping[str, Any],
           panels: list[Panel]) -> None:
    if isinstance(node, str):
        settings = configs.get(node, {})
        if not isinstance(settings, dict):
            raise LayoutError(f"{path}: the settings of panel {node!r} are not an object")
        title = settings.get(TITLE_KEY)
        panels.append(Panel(node, node.split("!")[0], str(title) if title else node, settings,
                            area))
        return
    if not isinstance(node, dict) or not {"first", "second"} <= set(node):
        raise LayoutError(f"{path}: a layout node is neither a panel id nor a split "
                          f"({json.dumps(node)[:60]})")
    try:
        direction = Split(node.get("direction", Split.ROW))
    except ValueError:
        raise LayoutError(f"{path}: split direction {node.get('direction')!r} is neither row "
                          "nor column") from None
    share = node.get("splitPercentage", 50)
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0 <= share <= 100:
        raise LayoutError(f"{path}: splitPercentage {share!r} is not a percentage")
    part = float(share) / 100.0
    if direction is Split.ROW:
        first = Rect(area.left, area.bottom, area.width * part, area.height)
        second = Rect(area.left + first.width, area.bottom, area.width - first.width, area.height)
    else:
        first = Rect(area.left, area.bottom + area.height * (1.0 - part), area.width,
                     area.height * part)
        second = Rect(area.left, area.bottom, area.width, area.height - first.height)
    _place(path, node["first"], first, configs, panels)
    _place(path, node["second"], second, configs, panels)
