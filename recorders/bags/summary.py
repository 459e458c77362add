"""What an import did with every topic of its bags: the closing table, and its JSON form (kept
in the log as the ``import_summary.json`` attachment)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

SUMMARY_ATTACHMENT = "import_summary.json"
SUMMARY_FORMAT = 1


class Action(StrEnum):
    MAPPED = "mapped"  # onto a contract topic, converted where needed
    KEPT = "kept"  # under its own name, as it is
    TF = "tf"  # read into the TF tree for composed poses
    SKIPPED = "skipped"
    MISSING = "missing"  # named by the profile, not in the bags


class SkipReason(StrEnum):
    NOT_IN_PROFILE = "not in profile"
    UNKNOWN_TYPE = "unknown type"  # a type the target cannot take
    NO_DEFINITION = "no definition"
    BAD_DEFINITION = "bad definition"
    INCOMPATIBLE = "incompatible definition"
    EMPTY = "empty"
    SHADOWED = "target taken"  # an earlier profile entry feeds the same target
    NAME_TAKEN = "name taken"  # a kept topic whose name a mapped topic uses
    FAILED = "every message failed"


@dataclass(frozen=True)
class TopicRow:
    source: str  # a source topic, or "tf PARENT -> CHILD" for a composed pose
    msgtype: str
    action: Action
    target: str = ""
    target_type: str = ""
    messages: int = 0  # in the bags
    written: int = 0
    failed: int = 0  # messages that did not convert
    reason: SkipReason | None = None
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"source": self.source, "type": self.msgtype, "action": self.action.value,
                "target": self.target, "target_type": self.target_type,
                "messages": self.messages, "written": self.written, "failed": self.failed,
                "reason": self.reason.value if self.reason else None, "note": self.note}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> TopicRow:
        reason = data.get("reason")
        return cls(str(data["source"]), str(data["type"]), Action(data["action"]),
                   str(data["target"]), str(data["target_type"]), int(data["messages"]),
                   int(data["written"]), int(data["failed"]),
                   SkipReason(reason) if reason else None, str(data["note"]))


@dataclass(frozen=True)
class ImportSummary:
    output: str
    bags: tuple[str, ...]
    profile: str
    rows: tuple[TopicRow, ...]

    @property
    def written(self) -> int:
        return sum(r.written for r in self.rows)

    def rows_with(self, action: Action) -> tuple[TopicRow, ...]:
        return tuple(r for r in self.rows if r.action is action)

    def row(self, source: str, target: str | None = None) -> TopicRow:
        for r in self.rows:
            if r.source == source and (target is None or r.target == target):
                return r
        raise KeyError(source)

    def to_json(self) -> dict[str, Any]:
        return {"format": SUMMARY_FORMAT, "output": self.output, "bags": list(self.bags),
                "profile": self.profile, "rows": [r.to_json() for r in self.rows]}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ImportSummary:
        if data.get("format") != SUMMARY_FORMAT:
            raise ValueError(f"import summary format {data.get('format')!r}, not {SUMMARY_FORMAT}")
        return cls(str(data["output"]), tuple(str(b) for b in data["bags"]), str(data["profile"]),
                   tuple(TopicRow.from_json(r) for r in data["rows"]))

    def dumps(self) -> bytes:
        return json.dumps(self.to_json(), indent=1, sort_keys=True).encode()

    def table(self) -> list[str]:
        """The closing table: mapped, kept, tf, then skipped and missing, one row per topic."""
        header = ["what", "source topic", "type", "->", "target", "msgs", "written", "note"]
        order = [Action.MAPPED, Action.KEPT, Action.TF, Action.SKIPPED, Action.MISSING]
        rows = [header]
        for action in order:
            for r in sorted(self.rows_with(action), key=lambda r: (r.target, r.source)):
                note = r.note
                if r.reason is not None:
                    note = f"{r.reason.value}: {note}" if note else r.reason.value
                if r.failed:
                    note = f"{r.failed} failed ({note})" if note else f"{r.failed} failed"
                arrow = "->" if r.target else ""
                rows.append([action.value, r.source, r.msgtype or "-", arrow, r.target,
                             str(r.messages) if action is not Action.MISSING else "-",
                             str(r.written) if action in (Action.MAPPED, Action.KEPT) else "-",
                             note])
        widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
        return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
                for row in rows]
