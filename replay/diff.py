"""`objnav diff A B`: what the decision node chose differently, decision by decision."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from objnav.messages import Topic
from objnav.messages import convert as c
from replay.engine import REPLAY_METADATA
from replay.reader import LogReader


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
            "decisions": {"a": self.decisions_a, "b": self.decisions_b, "aligned": self.aligned,
                          "changed": len(self.changes)},
            "first_divergence_ns": self.first.log_time_ns if self.first else None,
            "changes": [{"log_time_ns": ch.log_time_ns, "old": decision(ch.old),
                         "new": decision(ch.new)} for ch in self.changes],
        }

    def report(self, limit: int = 30) -> str:
        lines = []
        if self.open_loop:
            lines.append(f"{self.b} is an open-loop replay of {self.a}: the logged images do not "
                         "follow the new choices, so later decisions answer views the new policy "
                         "would not have seen.")
        lines.append(f"decisions: {self.decisions_a} in A, {self.decisions_b} in B, "
                     f"{self.aligned} at the same times, {len(self.changes)} differ")
        if self.first is None:
            lines.append("no decision differs")
            return "\n".join(lines)
        lines.append(f"first divergent decision at {(self.first.log_time_ns - self.start_ns) / 1e9:.2f} s")
        lines += ["", "| time (s) | A | B |", "|---|---|---|"]
        for change in self.changes[:limit]:
            lines.append(f"| {(change.log_time_ns - self.start_ns) / 1e9:.2f} | "
                         f"{_choice(change.old)} | {_choice(change.new)} |")
        if len(self.changes) > limit:
            lines.append(f"| … | {len(self.changes) - limit} more | |")
        return "\n".join(lines)


def _decisions(reader: LogReader) -> dict[int, c.Decision]:
    found: dict[int, c.Decision] = {}
    for message in reader.messages([Topic.DECISION]):
        found.setdefault(message.log_time_ns, c.decision_from_msg(message.message))
    return found


def diff_decisions(a: Path, b: Path) -> DecisionDiff:
    with LogReader(a) as ra, LogReader(b) as rb:
        old, new = _decisions(ra), _decisions(rb)
        start = min(ra.index.start_ns, rb.index.start_ns)
        replay_record = rb.metadata().get(REPLAY_METADATA, {})
        open_loop = replay_record.get("mode") == "open loop"
    result = DecisionDiff(a, b, start, len(old), len(new), open_loop=open_loop)
    for t in sorted(set(old) | set(new)):
        x, y = old.get(t), new.get(t)
        if x is not None and y is not None:
            result.aligned += 1
            if _same(x, y):
                continue
        result.changes.append(DecisionChange(t, x, y))
    return result
