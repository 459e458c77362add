"""Human-readable sizes, times and durations for command output."""

from __future__ import annotations

from datetime import UTC, datetime

NS_PER_S = 1_000_000_000


def size(n: int | float) -> str:
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(value) < 1024 or unit == "GiB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.2f} {unit}"
        value /= 1024
    return f"{value:.2f} TiB"


def stamp(ns: int) -> str:
    moment = datetime.fromtimestamp(ns / NS_PER_S, tz=UTC)
    return f"{moment:%Y-%m-%d %H:%M:%S}.{ns % NS_PER_S // 1_000_000:03d} UTC ({ns / NS_PER_S:.9f})"


def duration(ns: int) -> str:
    return f"{ns / NS_PER_S:.3f} s"


def table(rows: list[list[str]], indent: str = "  ") -> list[str]:
    if not rows:
        return []
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [indent + "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
            for row in rows]
