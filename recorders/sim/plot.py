"""A picture of an episode: the robot's path over the apartment's floor plan."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Polygon, Rectangle

from objnav.world.scene import Scene

ROOM_COLOURS = {"kitchen": "#fbe8c8", "office": "#dbe9f6", "bedroom": "#efdcf2",
                "corridor": "#eeeeee", "living room": "#e1f2dc", "dining room": "#f6e0d4",
                "bathroom": "#d9f2f0"}


def plot_episode(scene: Scene, trajectory: list[tuple[float, float, float]], target: str,
                 title: str, path: Path) -> None:
    """Write a PNG of the floor plan with the trajectory (start green, end red, target star)."""
    x0, y0, x1, y1 = scene.bounds()
    figure, axes = plt.subplots(figsize=(4.2, 4.2 * (y1 - y0) / max(x1 - x0, 1e-6) * 0.62 + 1.2),
                                dpi=120)
    for room in scene.rooms:
        axes.add_patch(Rectangle(room.min, room.max[0] - room.min[0], room.max[1] - room.min[1],
                                 facecolor=ROOM_COLOURS.get(room.type.value, "#f4f4f4"),
                                 edgecolor="none"))
        axes.text((room.min[0] + room.max[0]) / 2, room.max[1] - 0.3, room.name, ha="center",
                  va="top", fontsize=7, color="#555555")
    for wall in scene.walls():
        axes.add_patch(Polygon(wall.rect.corners(), closed=True, facecolor="#333333"))
    for furniture in scene.furniture:
        axes.add_patch(Polygon(furniture.footprint.corners(), closed=True, facecolor="#b9a48b",
                               edgecolor="#7a6650", linewidth=0.5))
    for obj in scene.objects:
        colour = "#d62728" if obj.coco_class == target else "#555555"
        axes.plot(*obj.center, marker="*" if obj.coco_class == target else ".", color=colour,
                  markersize=11 if obj.coco_class == target else 3)
    for furniture in scene.furniture:
        if furniture.coco_class == target:
            axes.plot(*furniture.center, marker="*", color="#d62728", markersize=11)
    if trajectory:
        xs = [p[1] for p in trajectory]
        ys = [p[2] for p in trajectory]
        axes.plot(xs, ys, color="#1f77b4", linewidth=1.2)
        axes.plot(xs[0], ys[0], "o", color="#2ca02c", markersize=6, label="start")
        axes.plot(xs[-1], ys[-1], "s", color="#d62728", markersize=5, label="end")
        axes.legend(loc="lower left", fontsize=6, framealpha=0.8)
    axes.set_xlim(x0 - 0.3, x1 + 0.3)
    axes.set_ylim(y0 - 0.3, y1 + 0.3)
    axes.set_aspect("equal")
    axes.set_title(title, fontsize=8)
    axes.tick_params(labelsize=6)
    figure.tight_layout()
    figure.savefig(path, format="png")
    plt.close(figure)
