"""Planar geometry for footprints: oriented rectangles, circles, and their contacts."""

from __future__ import annotations

import math
from dataclasses import dataclass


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
