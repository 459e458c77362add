"""`objnav diff A B`: what the decision node chose differently, decision by decision, and how
far apart the two runs' localisation and maps are.

Poses: the absolute trajectory error of B's /slam/pose against A's (A is the reference), and of
each against its own /ground_truth/pose where the log has one, as objnav eval trajectory
computes it (TUM association, SE(3) alignment). Maps: the last /map of each, compared cell by
cell where both know the cell: the IoU of their occupied cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from objnav.evaluation import AlignmentMethod, EvaluationError, absolute_trajectory_error, associate
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.slam.geometry import invert, matrix_from_pose
from objnav.times import seconds
from replay.errors import ReplayError
from replay.poses import read_poses
from replay.reader import LogReader
from replay.writing import REPLAY_METADATA

# ROS map_server's default occupied threshold: grids from other mappers carry probabilities.
OCCUPIED_AT = 65


@dataclass(frozen=True)
class DecisionChange:
    log_time_ns: int
    old: c.Decision | None
    new: c.Decision | None


def _choice(decision: c.Decision | None) -> str:
    if decision is None:
        return "(none)"
    chosen = f" {decision.chosen_class} ({decision.chosen_score:.2f})" if decision.chosen_class else ""
    return f"{decision.mode.name.lower()}{chosen}"


def _same(a: c.Decision, b: c.Decision) -> bool:
    return (a.mode, a.chosen_class, a.chosen_instance, a.goal) == (
        b.mode, b.chosen_class, b.chosen_instance, b.goal)


@dataclass
class DecisionDiff:
    a: Path
    b: Path
    start_ns: int
    decisions_a: int = 0
    decisions_b: int = 0
    aligned: int = 0
    changes: list[DecisionChange] = field(default_factory=list)
    open_loop: bool = False
    replayed: str = "B"  # which of the two is the replay, when one is
    poses: list[PoseComparison] = field(default_factory=list)
    maps: MapComparison | None = None
    notes: list[str] = field(default_factory=list)  # what could not be compared, and why

    @property
    def first(self) -> DecisionChange | None:
        return self.changes[0] if self.changes else None

    def to_json(self) -> dict[str, Any]:
        def decision(d: c.Decision | None) -> dict[str, Any] | None:
            if d is None:
                return None
            return {"mode": d.mode.name.lower(), "chosen_class": d.chosen_class,
                    "chosen_instance": d.chosen_instance, "chosen_score": d.chosen_score,
                    "reason": d.reason}

        return {
            "a": str(self.a), "b": str(self.b), "open_loop": self.open_loop,
            "replayed": self.replayed if self.open_loop else None,
            "decisions": {"a": self.decisions_a, "b": self.decisions_b, "aligned": self.aligned,
                          "changed": len(self.changes)},
            "first_divergence_ns": self.first.log_time_ns if self.first else None,
            "changes": [{"log_time_ns": ch.log_time_ns, "old": decision(ch.old),
                         "new": decision(ch.new)} for ch in self.changes],
            "poses": [p.to_json() for p in self.poses],
            "maps": self.maps.to_json() if self.maps is not None else None,
            "notes": list(self.notes),
        }

    def report(self, limit: int = 30) -> str:
        lines = []
        if self.open_loop:
            replay, source = (self.b, self.a) if self.replayed == "B" else (self.a, self.b)
            lines.append(f"{replay} is an open-loop replay (of {source} or its source): the "
                         "logged images do not follow the new choices, so later decisions, poses "
                         "and maps answer views the new brain would not have seen.")
        for pose in self.poses:
            lines.append(pose.line())
        if self.maps is not None:
            lines.append(self.maps.line())
        lines.extend(f"({note})" for note in self.notes)
        lines.append(f"decisions: {self.decisions_a} in A, {self.decisions_b} in B, "
                     f"{self.aligned} at the same times, {len(self.changes)} differ")
        if self.first is None:
            lines.append("no decision differs")
            return "\n".join(lines)
        lines.append("first divergent decision at "
                     f"{seconds(self.first.log_time_ns - self.start_ns, 2)} s")
        lines += ["", "| time (s) | A | B |", "|---|---|---|"]
        for change in self.changes[:limit]:
            lines.append(f"| {seconds(change.log_time_ns - self.start_ns, 2)} | "
                         f"{_choice(change.old)} | {_choice(change.new)} |")
        if len(self.changes) > limit:
            lines.append(f"| … | {len(self.changes) - limit} more | |")
        return "\n".join(lines)


@dataclass(frozen=True)
class PoseComparison:
    """The ATE of one pose series against a reference."""

    estimate: str  # e.g. "B /slam/pose"
    reference: str
    pairs: int
    rmse_m: float
    max_m: float

    def to_json(self) -> dict[str, Any]:
        return {"estimate": self.estimate, "reference": self.reference, "pairs": self.pairs,
                "ate_rmse_m": self.rmse_m, "ate_max_m": self.max_m, "alignment": "se3"}

    def line(self) -> str:
        return (f"poses: ATE of {self.estimate} against {self.reference}: RMSE {self.rmse_m:.4f} m, "
                f"max {self.max_m:.4f} m ({self.pairs} pairs, SE(3) alignment)")


@dataclass(frozen=True)
class MapComparison:
    """The last /map of A and of B, over the cells both know."""

    stamp_a_ns: int
    stamp_b_ns: int
    known_a: int
    known_b: int
    known_both: int
    occupied_a: int  # of the cells both know
    occupied_b: int
    occupied_iou: float
    agreement: float  # share of the cells both know that both call the same

    def to_json(self) -> dict[str, Any]:
        return {"stamp_a_ns": self.stamp_a_ns, "stamp_b_ns": self.stamp_b_ns,
                "known_a": self.known_a, "known_b": self.known_b, "known_both": self.known_both,
                "occupied_a": self.occupied_a, "occupied_b": self.occupied_b,
                "occupied_iou": self.occupied_iou, "agreement": self.agreement}

    def line(self) -> str:
        return (f"maps: occupied IoU {self.occupied_iou:.3f} over the {self.known_both} cells both "
                f"last maps know (A knows {self.known_a}, B {self.known_b}; {self.agreement:.1%} "
                "of them agree)")


def _ate(reference: Path, reference_topic: str, estimate: Path, estimate_topic: str,
         labels: tuple[str, str]) -> PoseComparison:
    gt = read_poses(reference, reference_topic)
    est = read_poses(estimate, estimate_topic)
    matches = associate(gt, est)
    ate = absolute_trajectory_error(gt, est, matches, AlignmentMethod.SE3)
    return PoseComparison(labels[0], labels[1], len(matches), ate.translation_m.rmse,
                          ate.translation_m.max)


def compare_poses(a: Path, b: Path, topics_a: set[str],
                  topics_b: set[str]) -> tuple[list[PoseComparison], list[str]]:
    slam, truth = Topic.SLAM_POSE.value, Topic.GROUND_TRUTH_POSE.value
    wanted = [(a, slam, b, slam, ("B /slam/pose", "A /slam/pose"), slam in topics_a and slam in topics_b,
               f"no {slam} in {'A' if slam not in topics_a else 'B'}: poses not compared")]
    for name, path, topics in (("A", a, topics_a), ("B", b, topics_b)):
        wanted.append((path, truth, path, slam, (f"{name} /slam/pose", f"{name} {truth}"),
                       slam in topics and truth in topics, ""))
    found, notes = [], []
    for ref, ref_topic, est, est_topic, labels, present, missing in wanted:
        if not present:
            if missing:
                notes.append(missing)
            continue
        try:
            found.append(_ate(ref, ref_topic, est, est_topic, labels))
        except (EvaluationError, ReplayError) as err:
            notes.append(f"{labels[0]} against {labels[1]}: {err}")
    return found, notes


def _last_grid(reader: LogReader) -> c.Grid | None:
    grid = None
    for message in reader.messages([Topic.MAP]):
        grid = message.message
    return c.grid_from_msg(grid) if grid is not None else None


def compare_maps(a: c.Grid, b: c.Grid) -> MapComparison:
    """B read at the centres of A's cells (both in their map frame, which a replay shares)."""
    rows, cols = a.cells.shape
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    local = np.stack([(j.ravel() + 0.5) * a.resolution, (i.ravel() + 0.5) * a.resolution,
                      np.zeros(i.size), np.ones(i.size)])
    in_b = invert(matrix_from_pose(b.origin)) @ matrix_from_pose(a.origin) @ local
    b_cols = np.floor(in_b[0] / b.resolution).astype(np.intp)
    b_rows = np.floor(in_b[1] / b.resolution).astype(np.intp)
    inside = ((b_rows >= 0) & (b_rows < b.cells.shape[0]) & (b_cols >= 0)
              & (b_cols < b.cells.shape[1]))
    cells_a = a.cells.ravel().astype(np.int16)
    cells_b = np.full(cells_a.shape, -1, dtype=np.int16)
    cells_b[inside] = b.cells[b_rows[inside], b_cols[inside]]
    both = (cells_a >= 0) & (cells_b >= 0)
    occupied_a = both & (cells_a >= OCCUPIED_AT)
    occupied_b = both & (cells_b >= OCCUPIED_AT)
    union = int(np.count_nonzero(occupied_a | occupied_b))
    known_both = int(np.count_nonzero(both))
    same = int(np.count_nonzero(both & (occupied_a == occupied_b)))
    return MapComparison(
        a.stamp_ns, b.stamp_ns, int(np.count_nonzero(a.cells >= 0)),
        int(np.count_nonzero(b.cells >= 0)), known_both, int(np.count_nonzero(occupied_a)),
        int(np.count_nonzero(occupied_b)),
        int(np.count_nonzero(occupied_a & occupied_b)) / union if union else math.nan,
        same / known_both if known_both else math.nan)


def _decisions(reader: LogReader) -> dict[int, c.Decision]:
    found: dict[int, c.Decision] = {}
    for message in reader.messages([Topic.DECISION]):
        found.setdefault(message.log_time_ns, c.decision_from_msg(message.message))
    return found


def diff_decisions(a: Path, b: Path) -> DecisionDiff:
    with LogReader(a) as ra, LogReader(b) as rb:
        old, new = _decisions(ra), _decisions(rb)
        start = min(ra.index.start_ns, rb.index.start_ns)
        replays = [r.metadata().get(REPLAY_METADATA, {}).get("mode") == "open loop"
                   for r in (ra, rb)]
        topics_a = {t.topic for t in ra.topics()}
        topics_b = {t.topic for t in rb.topics()}
        grid_a, grid_b = _last_grid(ra), _last_grid(rb)
    result = DecisionDiff(a, b, start, len(old), len(new), open_loop=any(replays),
                          replayed="B" if replays[1] or not replays[0] else "A")
    result.poses, result.notes = compare_poses(a, b, topics_a, topics_b)
    if grid_a is not None and grid_b is not None:
        result.maps = compare_maps(grid_a, grid_b)
    else:
        result.notes.append(f"no {Topic.MAP} in {'A' if grid_a is None else 'B'}: maps not "
                            "compared")
    for t in sorted(set(old) | set(new)):
        x, y = old.get(t), new.get(t)
        if x is not None and y is not None:
            result.aligned += 1
            if _same(x, y):
                continue
        result.changes.append(DecisionChange(t, x, y))
    return result
