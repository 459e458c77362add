"""Draw the package layers from the code's imports: ``python docs/scripts/import_graph.py``
writes docs/images/layers.png.

Every ``import`` and ``from … import`` in the four packages counts, those inside functions too
(the command layer and the simulator import lazily). A box is a package one level down
(``objnav.policy``, ``recorders.sim``), or a module named in ``SPLIT`` that stands on its own
(replay's resimulation, the navigation benchmark); an arrow points from the importer to what it
imports. Boxes sit in rows by layer, the core at the bottom: an arrow that points up breaks the
layering and is drawn red; one into the simulator is drawn orange. Imports within a row (the
core's packages among themselves) are not drawn.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("objnav", "recorders", "replay", "bench")
# Modules drawn as boxes of their own: the only places above the simulator's layer that may
# re-run it.
SPLIT = ("replay.resim", "bench.navigation")
# Rows, bottom to top; a box's row is the first whose prefix it starts with.
ROWS = (("objnav",), ("recorders",), ("replay",), ("bench",), ("objnav.cli",))
SIMULATOR = "recorders.sim"
GAP = 1.45  # box centres apart in the fullest row (a box is 1.25 wide)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_files() -> Iterator[Path]:
    for package in PACKAGES:
        yield from sorted((REPO / package).rglob("*.py"))


def imported_modules(path: Path) -> Iterator[str]:
    """The absolute module names ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    own = module_name(path).split(".")
    package = own if path.name == "__init__.py" else own[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[:len(package) - node.level + 1], *filter(None, [base])])
            yield base
            # ``from replay import resim`` imports the module replay.resim.
            yield from (f"{base}.{alias.name}" for alias in node.names)


def box(module: str) -> str | None:
    """The box a module is drawn in, or None outside the four packages."""
    parts = module.split(".")
    if parts[0] not in PACKAGES:
        return None
    for split in SPLIT:
        if module == split or module.startswith(split + "."):
            return split
    if len(parts) == 1:
        return parts[0]
    # Top-level modules of a package (objnav.brain, replay.engine) belong to the package's box,
    # subpackages (folders) get boxes of their own.
    if (REPO / parts[0] / parts[1]).is_dir():
        return ".".join(parts[:2])
    return parts[0]


def edges() -> dict[tuple[str, str], set[str]]:
    """(importer box, imported box) -> the importing modules, for every import between boxes."""
    found: dict[tuple[str, str], set[str]] = defaultdict(set)
    for path in source_files():
        name = module_name(path)
        source = box(name)
        for imported in imported_modules(path):
            target = box(imported)
            if source is None or target is None or target == source:
                continue
            # ``from objnav import errors`` also names ``objnav.errors``: count the deepest.
            found[(source, target)].add(name)
    return dict(found)


def module_edges() -> dict[str, set[str]]:
    """Each module of the four packages and the modules (of the four) it imports."""
    known = {module_name(p) for p in source_files()}
    found: dict[str, set[str]] = {}
    for path in source_files():
        found[module_name(path)] = {m for m in imported_modules(path) if m in known}
    return found


def row(name: str) -> int:
    best = 0
    for index, prefixes in enumerate(ROWS):
        if any(name == p or name.startswith(p + ".") for p in prefixes):
            best = index
    return best


def draw(output: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    graph = edges()
    boxes = sorted({b for pair in graph for b in pair} | {box(module_name(p)) or "" for p in
                                                           source_files()} - {""})
    rows: dict[int, list[str]] = defaultdict(list)
    for name in boxes:
        rows[row(name)].append(name)
    width = max(len(members) for members in rows.values())
    place: dict[str, tuple[float, float]] = {}
    span = width * GAP
    for level, members in rows.items():
        members.sort()
        step = span / len(members)
        for i, name in enumerate(members):
            place[name] = ((i + 0.5) * step, level * 2.0)
    fig, ax = plt.subplots(figsize=(3.5 + span * 1.1, 1.5 + 1.9 * len(rows)))
    box_w, box_h = 1.25, 0.55
    for (source, target), importers in sorted(graph.items()):
        if row(source) == row(target):
            continue  # within a layer (the core's packages among themselves): not layering
        (x0, y0), (x1, y1) = place[source], place[target]
        upward = row(target) > row(source)
        colour = "#d62728" if upward else "#ff7f0e" if target == SIMULATOR else "#7f7f7f"
        ax.add_patch(FancyArrowPatch(
            (x0, y0 - box_h / 2 if y1 < y0 else y0 + box_h / 2),
            (x1, y1 + box_h / 2 if y1 < y0 else y1 - box_h / 2),
            arrowstyle="-|>", mutation_scale=9, color=colour, alpha=0.9 if colour != "#7f7f7f"
            else 0.35, linewidth=0.6 + 0.25 * min(len(importers), 6),
            zorder=1))
    fills = {"objnav": "#cfe2f3", "recorders": "#fce5cd", "replay": "#d9ead3", "bench": "#ead1dc"}
    for name, (x, y) in place.items():
        fill = "#fff2cc" if name.startswith("objnav.cli") else fills[name.split(".")[0]]
        ax.add_patch(FancyBboxPatch((x - box_w / 2, y - box_h / 2), box_w, box_h,
                                    boxstyle="round,pad=0.02", facecolor=fill,
                                    edgecolor="#444444", zorder=2))
        ax.text(x, y, name, ha="center", va="center", fontsize=8.5, zorder=3)
    labels = ("objnav core", "recorders (write logs)", "replay (read, re-run, verify)",
              "bench (sim episodes, evaluation, benchmarks)", "objnav.cli (commands)")
    for level, label in enumerate(labels):
        if level in rows:
            ax.text(-0.2, level * 2.0, label, ha="right", va="center", fontsize=10,
                    fontweight="bold")
    ax.set_xlim(-3.6, span + 0.2)
    ax.set_ylim(-1.0, 2.0 * (len(ROWS) - 1) + 1.0)
    ax.axis("off")
    ax.set_title("objnav packages, drawn from their imports (arrow: imports; orange: into the "
                 "simulator; red: against the layers)", fontsize=10)
    fig.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=110)
    plt.close(fig)


def main(argv: list[str]) -> int:
    output = Path(argv[0]) if argv else REPO / "docs" / "images" / "layers.png"
    draw(output)
    print(output)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
