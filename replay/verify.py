"""Verification: every replayed output against the logged one, byte for byte (or differing in
floating-point rounding only, ``replay.rounding``), per topic, with the first divergence."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from objnav.messages import Role, Topic, topics_with_role
from objnav.messages.typestore import typestore
from replay.engine import Output, ReplayResult
from replay.errors import ReplayError
from replay.jsonify import to_jsonable
from replay.modes import Nodes
from replay.reader import LogReader
from replay.realrun import (
    REAL_COPIED,
    REALRUN_ATTACHMENT,
)
from replay.rebuild import LOGGED_BY_POLICY_REPLAY, is_real_run
from replay.rounding import rounding_difference
from replay.writing import REPLAY_METADATA

log = logging.getLogger("replay")


# Outputs added to the contract later, with the output each comes with: a log that has the
# companion but not the added topic was recorded before it existed, and verifies without it.
ADDED_OUTPUTS: dict[str, str] = {Topic.SLAM_STATUS: Topic.SLAM_POSE}


OUTPUT_TOPICS = topics_with_role(Role.OUTPUT)


@dataclass
class TopicComparison:
    topic: str
    matched: int = 0
    mismatched: int = 0
    missing: int = 0  # logged, not replayed
    extra: int = 0  # replayed, not logged
    # Messages whose bytes differ in floating-point rounding only (replay.rounding), and by how
    # much at most.
    rounded: int = 0
    largest_rounding: float = 0.0

    @property
    def identical(self) -> bool:
        """Every message byte for byte."""
        return self.equivalent and not self.rounded

    @property
    def equivalent(self) -> bool:
        """Every message byte for byte, or differing in floating-point rounding only."""
        return not (self.mismatched or self.missing or self.extra)


@dataclass(frozen=True)
class Divergence:
    log_time_ns: int
    topic: str
    index: int
    kind: str  # mismatch, missing, extra
    fields: tuple[str, ...] = ()


@dataclass
class VerifyReport:
    source: Path
    topics: list[TopicComparison]
    first: Divergence | None
    # Replayed outputs the log was recorded before (ADDED_OUTPUTS), so not compared.
    not_compared: tuple[str, ...] = ()

    @property
    def identical(self) -> bool:
        return all(t.identical for t in self.topics)

    @property
    def equivalent(self) -> bool:
        """Identical, or differing in floating-point rounding only (as a CPU with other vector
        kernels than the recording's computes)."""
        return all(t.equivalent for t in self.topics)

    @property
    def rounded(self) -> list[TopicComparison]:
        """The topics with messages that differ in rounding only."""
        return [t for t in self.topics if t.rounded]

    def to_json(self) -> dict[str, Any]:
        return {
            "log": str(self.source), "identical": self.identical, "equivalent": self.equivalent,
            "topics": {t.topic: {"matched": t.matched, "mismatched": t.mismatched,
                                 "missing": t.missing, "extra": t.extra, "rounded": t.rounded,
                                 "largest_rounding": t.largest_rounding}
                       for t in self.topics},
            "first_divergence": None if self.first is None else {
                "log_time_ns": self.first.log_time_ns, "topic": self.first.topic,
                "index": self.first.index, "kind": self.first.kind,
                "fields": list(self.first.fields)},
            "not_compared": list(self.not_compared),
        }


def field_differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted paths where two JSON-like values differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        found = []
        for key in sorted(set(a) | set(b)):
            found += field_differences(a.get(key), b.get(key), f"{path}.{key}" if path else key)
        return found
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        found = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found += field_differences(x, y, f"{path}[{i}]")
        return found
    return [] if a == b else [path or "(message)"]


def check_verifiable(reader: LogReader) -> None:
    """Refuse to verify an imported run: its outputs were made by the robot, not by a brain
    objnav can rebuild, so there is nothing they should equal."""
    if is_real_run(reader) and reader.attachment(REALRUN_ATTACHMENT) is None:
        raise ReplayError(f"{reader.path}: an imported run; its logged outputs come from the "
                          "robot, not from a brain replay can rebuild, so there is nothing to "
                          "verify against (replay it with -o OUT, then verify OUT)")


def recorded_start(reader: LogReader) -> int | None:
    """The start time of the partial replay that wrote this log, if one did."""
    text = reader.metadata().get(REPLAY_METADATA, {}).get("start_ns", "")
    return int(text) if text.isdigit() else None


def _comparable_until(reader: LogReader) -> int | None:
    """For a truncated log, the time of its last input: what that input made may have been in
    the lost part, so outputs are compared only before it (None: compare everything)."""
    if reader.index.truncated_at is None:
        return None
    last = max((m.log_time_ns for m in reader.raw_messages(topics_with_role(Role.INPUT))),
               default=None)
    if last is not None:
        log.warning("%s: truncated: outputs compared up to its last complete input, at log time "
                    "%d", reader.path, last)
    return last


def verify(reader: LogReader, result: ReplayResult, nodes: Nodes = Nodes.ALL) -> VerifyReport:
    """Every replayed output against the logged one; from ``result.start_ns`` on when the replay
    started later."""
    check_verifiable(reader)
    until = _comparable_until(reader)
    present = {t.topic for t in reader.topics()}
    produced = set(OUTPUT_TOPICS) - (set(LOGGED_BY_POLICY_REPLAY) if nodes is Nodes.POLICY else set())
    if result.real_run:  # a robot's own /tf is copied into its replays; its brain makes none
        produced -= set(REAL_COPIED)
    newer = {t for t, companion in ADDED_OUTPUTS.items() if t not in present and companion in present}
    topics = sorted(((produced & present) | {o.topic for o in result.outputs}) - newer)
    logged: dict[str, list[tuple[int, bytes, str]]] = {t: [] for t in topics}
    for message in reader.raw_messages(topics, start_ns=result.start_ns, end_ns=until):
        logged[message.topic].append((message.log_time_ns, message.data, message.msgtype))
    replayed: dict[str, list[Output]] = {t: [] for t in topics}
    for output in result.outputs:
        if output.topic in replayed and (until is None or output.log_time_ns < until):
            replayed[output.topic].append(output)
    comparisons = []
    divergences: list[Divergence] = []
    store = typestore()
    for topic in topics:
        comparison = TopicComparison(topic)
        old, new = logged[topic], replayed[topic]
        for i in range(max(len(old), len(new))):
            if i >= len(new):
                comparison.missing += 1
                divergences.append(Divergence(old[i][0], topic, i, "missing"))
            elif i >= len(old):
                comparison.extra += 1
                divergences.append(Divergence(new[i].log_time_ns, topic, i, "extra"))
            elif old[i][0] == new[i].log_time_ns and old[i][1] == new[i].data:
                comparison.matched += 1
            else:
                fields: tuple[str, ...] = ()
                try:
                    a = to_jsonable(store.deserialize_cdr(old[i][1], old[i][2]), None)
                    b = to_jsonable(store.deserialize_cdr(new[i].data, new[i].msgtype), None)
                except Exception:  # a damaged logged message: the bytes differ, that is all
                    a = b = None
                    fields = ("(undecodable logged message)",)
                rounding = (rounding_difference(a, b)
                            if a is not None and old[i][0] == new[i].log_time_ns else None)
                if rounding is not None:
                    comparison.rounded += 1
                    comparison.largest_rounding = max(comparison.largest_rounding, rounding)
                    continue
                comparison.mismatched += 1
                if a is not None:
                    fields = tuple(field_differences(a, b)[:8])
                if old[i][0] != new[i].log_time_ns:
                    fields = ("log_time", *fields)
                divergences.append(Divergence(min(old[i][0], new[i].log_time_ns), topic, i,
                                              "mismatch", fields))
        comparisons.append(comparison)
    first = min(divergences, key=lambda d: (d.log_time_ns, d.topic, d.index), default=None)
    not_compared = tuple(sorted(t for t in newer if any(o.topic == t for o in result.outputs)))
    return VerifyReport(reader.path, comparisons, first, not_compared)
