"""The layers hold, as docs/scripts/import_graph.py reads them from the code's imports (every
import, those inside functions too): the objnav core imports neither recorders, replay nor
bench; recorders imports neither replay nor bench; replay imports no bench and the simulator
only where it re-runs one (resim)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parent.parent


def _graph() -> ModuleType:
    spec = importlib.util.spec_from_file_location("import_graph", REPO / "docs/scripts/import_graph.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GRAPH = _graph()
IMPORTS: dict[str, set[str]] = GRAPH.module_edges()


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _importers(of: str, among: str) -> set[str]:
    return {m for m, imported in IMPORTS.items() if _within(m, among)
            and any(_within(i, of) for i in imported)}


def test_the_graph_reads_the_lazy_imports_too() -> None:
    # objnav.cli.sim imports the simulator inside its command functions only.
    assert any(_within(i, "recorders.sim") for i in IMPORTS["objnav.cli.sim"])
    assert "replay.reader" in IMPORTS["replay.engine"]


def test_the_core_imports_no_outer_package() -> None:
    core = {m for m in IMPORTS if _within(m, "objnav") and not _within(m, "objnav.cli")}
    assert len(core) > 50
    for outer in ("recorders", "replay", "bench"):
        assert not {m for m in core if any(_within(i, outer) for i in IMPORTS[m])}, outer


def test_recorders_write_and_import_no_reader() -> None:
    for outer in ("replay", "bench"):
        assert not _importers(outer, "recorders"), outer


def test_replay_runs_the_simulator_only_to_resimulate() -> None:
    assert _importers("recorders.sim", "replay") == {"replay.resim"}
    assert not _importers("bench", "replay")


def test_every_box_of_the_drawing_is_a_package_or_a_named_module() -> None:
    boxes = {GRAPH.box(m) for m in IMPORTS}
    assert {"objnav.world", "recorders.sim", "replay", "replay.resim", "bench.navigation",
            "objnav.cli"} <= boxes
    edges = GRAPH.edges()
    assert ("replay.resim", "recorders.sim") in edges
    assert all(GRAPH.row(target) <= GRAPH.row(source) for source, target in edges
               if not (source.startswith("objnav.") and target == "objnav")), \
        [(s, t) for s, t in edges if GRAPH.row(t) > GRAPH.row(s)]
