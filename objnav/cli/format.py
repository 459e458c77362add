"""Human-readable sizes, times and durations for command output, and its JSON form.

Log times are integer nanoseconds: they are printed from the integer (``objnav.times``), never
through a float, so that 39.4 s prints as 39.400000000, not 39.400000095."""

from __future__ import annotations

import json
from datetime import UTC, datetime

from objnav.times import NS_PER_S, seconds


def size(n: int | float) -> str:
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(value) < 1024 or unit == "GiB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.2f} {unit}"
        value /= 1024
    return f"{value:.2f} TiB"


def stamp(ns: int) -> str:
    """A log time as UTC date and time (milliseconds) with its exact UNIX seconds."""
    whole, fraction = divmod(ns, NS_PER_S)
    moment = datetime.fromtimestamp(whole, tz=UTC)
    return f"{moment:%Y-%m-%d %H:%M:%S}.{fraction // 1_000_000:03d} UTC ({seconds(ns)})"


def duration(ns: int, digits: int = 3) -> str:
    return f"{seconds(ns, digits)} s"


def json_text(document: object) -> str:
    """``document`` as the one JSON document of a command's --json output: indented, arrays in
    full, enums as values, paths as text, non-finite floats as null."""
    from replay.jsonify import to_jsonable

    return json.dumps(to_jsonable(document, max_items=None), indent=2, allow_nan=False)


def print_json(document: object) -> None:
    print(json_text(document))


def table(rows: list[list[str]], indent: str = "  ") -> list[str]:
    if not rows:
        return []
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [indent + "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
            for row in rows]
