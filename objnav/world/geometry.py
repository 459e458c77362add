"""Planar geometry for footprints: oriented rectangles, circles, and their contacts."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Generic, TypeVar


@dataclass(frozen=True)
class Rect:
    """An oriented rectangle: centre, full size along its own axes, rotation (rad)."""

    cx: float
    cy: float
    sx: float
    sy: float
    yaw: float = 0.0

    def corners(self) -> list[tuple[float, float]]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.sx / 2, self.sy / 2
        return [(self.cx + c * dx - s * dy, self.cy + s * dx + c * dy)
                for dx, dy in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]

    def to_local(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.cx, y - self.cy
        return (c * dx + s * dy, -s * dx + c * dy)

    def distance_to_point(self, x: float, y: float) -> float:
        """Distance from (x, y) to the rectangle (0 inside)."""
        lx, ly = self.to_local(x, y)
        ex = max(abs(lx) - self.sx / 2, 0.0)
        ey = max(abs(ly) - self.sy / 2, 0.0)
        return math.hypot(ex, ey)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        lx, ly = self.to_local(x, y)
        return abs(lx) <= self.sx / 2 + margin and abs(ly) <= self.sy / 2 + margin

    def bounds(self) -> tuple[float, float, float, float]:
        xs, ys = zip(*self.corners(), strict=True)
        return (min(xs), min(ys), max(xs), max(ys))


def _axes(rect: Rect) -> list[tuple[float, float]]:
    c, s = math.cos(rect.yaw), math.sin(rect.yaw)
    return [(c, s), (-s, c)]


def rects_overlap(a: Rect, b: Rect, tolerance: float = 1e-6) -> bool:
    """True when the interiors intersect (separating axis test); touching is not overlapping."""
    corners_a, corners_b = a.corners(), b.corners()
    for ax, ay in _axes(a) + _axes(b):
        pa = [x * ax + y * ay for x, y in corners_a]
        pb = [x * ax + y * ay for x, y in corners_b]
        if max(pa) <= min(pb) + tolerance or max(pb) <= min(pa) + tolerance:
            return False
    return True


def circle_hits(rects: list[Rect], x: float, y: float, radius: float) -> bool:
    return any(r.distance_to_point(x, y) < radius for r in rects)


def clearance(rects: list[Rect], x: float, y: float) -> float:
    return min((r.distance_to_point(x, y) for r in rects), default=math.inf)


T = TypeVar("T")


class RectIndex(Generic[T]):
    """Rectangles bucketed by the grid cells their bounding boxes cover, so that finding the
    ones near a rectangle costs the cells it covers, not a pass over all of them (scene
    validation is then near-linear in the number of things, not quadratic)."""

    def __init__(self, cell_m: float) -> None:
        self._cell = cell_m
        self._buckets: dict[tuple[int, int], list[int]] = {}
        self._items: list[tuple[Rect, T]] = []

    def _cells(self, bounds: tuple[float, float, float, float]) -> list[tuple[int, int]]:
        x0, y0, x1, y1 = (math.floor(v / self._cell) for v in bounds)
        return [(i, j) for i in range(x0, x1 + 1) for j in range(y0, y1 + 1)]

    def add(self, rect: Rect, item: T) -> None:
        index = len(self._items)
        self._items.append((rect, item))
        for cell in self._cells(rect.bounds()):
            self._buckets.setdefault(cell, []).append(index)

    def near(self, bounds: tuple[float, float, float, float]) -> list[tuple[Rect, T]]:
        """The rectangles whose cells meet ``bounds`` (x0, y0, x1, y1), in the order added."""
        found = sorted({i for cell in self._cells(bounds) for i in self._buckets.get(cell, ())})
        return [self._items[i] for i in found]

    def overlapping(self, rect: Rect) -> list[T]:
        """The items whose rectangles overlap ``rect`` (interiors intersect)."""
        return [item for other, item in self.near(rect.bounds()) if rects_overlap(rect, other)]
