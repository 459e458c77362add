"""Foxglove layouts read as Foxglove lays them out: the split tree's areas, settings and titles,
and one-line errors for files that are no layout."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from objnav.paths import datasets_dir
from replay.layout import LayoutError, PanelKind, Rect, load_layout


def write(tmp_path: Path, document: Any) -> Path:
    path = tmp_path / "layout.json"
    path.write_text(json.dumps(document))
    return path


def test_the_shipped_layout_places_its_five_panels_by_its_split_percentages() -> None:
    panels = load_layout(datasets_dir() / "foxglove" / "objnav.json")
    by_id = {p.panel_id: p for p in panels}
    assert [p.panel_id for p in panels] == ["Image!color", "Image!depth", "3D!scene",
                                            "RawMessages!decision", "Plot!cmd_vel"]
    # row 35 %: images on the left, colour above depth; on the right 3-D above (60 %) the rest.
    assert by_id["Image!color"].rect == pytest.approx(Rect(0.0, 0.5, 0.35, 0.5))
    assert by_id["Image!depth"].rect == pytest.approx(Rect(0.0, 0.0, 0.35, 0.5))
    assert by_id["3D!scene"].rect == pytest.approx(Rect(0.35, 0.4, 0.65, 0.6))
    assert by_id["RawMessages!decision"].rect == pytest.approx(Rect(0.35, 0.0, 0.325, 0.4))
    assert by_id["Plot!cmd_vel"].rect == pytest.approx(Rect(0.675, 0.0, 0.325, 0.4))
    assert {p.kind for p in panels} == set(PanelKind)
    assert by_id["3D!scene"].settings["followTf"] == "map"
    assert by_id["RawMessages!decision"].title == "decision"


def test_a_panel_without_settings_or_title_is_named_by_its_id(tmp_path: Path) -> None:
    path = write(tmp_path, {"configById": {"Plot!a": {"foxglovePanelTitle": "speeds"}},
                            "layout": {"direction": "column", "first": "Plot!a",
                                       "second": "Map!b", "splitPercentage": 25}})
    first, second = load_layout(path)
    assert (first.title, first.rect) == ("speeds", Rect(0.0, 0.75, 1.0, 0.25))
    assert (second.title, second.kind, dict(second.settings)) == ("Map!b", "Map", {})
    assert second.rect == Rect(0.0, 0.0, 1.0, 0.75)
    assert load_layout(write(tmp_path, {"layout": "Image!only"}))[0].rect == Rect(0, 0, 1, 1)


@pytest.mark.parametrize(("document", "problem"), [
    ("[1, 2", "not JSON"),
    ([], "not a Foxglove layout (no 'layout' tree of panels)"),
    ({"configById": {}}, "not a Foxglove layout (no 'layout' tree of panels)"),
    ({"configById": [], "layout": "Plot!a"}, "'configById' is not an object"),
    ({"layout": {"first": "Plot!a"}}, "neither a panel id nor a split"),
    ({"layout": {"direction": "diagonal", "first": "Plot!a", "second": "Plot!b"}},
     "split direction 'diagonal' is neither row nor column"),
    ({"layout": {"first": "Plot!a", "second": "Plot!b", "splitPercentage": 150}},
     "splitPercentage 150 is not a percentage"),
    ({"configById": {"Plot!a": 3}, "layout": "Plot!a"}, "settings of panel 'Plot!a'"),
])
def test_a_file_that_is_no_layout_is_refused_in_one_line(tmp_path: Path, document: Any,
                                                          problem: str) -> None:
    path = tmp_path / "layout.json"
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    with pytest.raises(LayoutError) as caught:
        load_layout(path)
    assert str(caught.value).startswith(f"{path}: ") and problem in str(caught.value)
    assert "\n" not in str(caught.value)


def test_a_missing_layout_is_named(tmp_path: Path) -> None:
    with pytest.raises(LayoutError, match=r"nothing\.json: no such layout file"):
        load_layout(tmp_path / "nothing.json")
