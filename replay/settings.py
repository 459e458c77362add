"""What-if settings: a dotted ``KEY=VALUE`` (``oracle.min_pixels=50``) set on a configuration
dataclass, parsed like the value it replaces; the configuration's own checks still apply."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from enum import Enum
from typing import Any

from objnav.errors import ObjnavError
from replay.errors import ReplayError


def _coerce(current: Any, text: str, key: str) -> Any:
    if isinstance(current, bool):
        if text.lower() in ("true", "1", "yes"):
            return True
        if text.lower() in ("false", "0", "no"):
            return False
        raise ReplayError(f"--set {key}={text}: expected true or false")
    if isinstance(current, Enum):
        enum = type(current)
        try:
            # An enum of numbers (a revision) is set by its number, as config.json holds it.
            return enum(int(text)) if isinstance(current, int) else enum(text)
        except ValueError:
            raise ReplayError(f"--set {key}={text}: not one of "
                              f"{', '.join(str(e.value) for e in enum)}") from None
    for kind in (int, float):
        if isinstance(current, kind):
            try:
                return kind(text)
            except ValueError:
                raise ReplayError(f"--set {key}={text}: expected {kind.__name__}") from None
    if isinstance(current, str):
        return text
    raise ReplayError(f"--set {key}: cannot set a value of type {type(current).__name__}")


def apply_setting(config: Any, key: str, text: str, full_key: str | None = None,
                  known_extra: Sequence[str] = ()) -> Any:
    """``config`` with the dotted ``key`` set from ``text`` (typed like the current value);
    ``known_extra`` names settings handled elsewhere (listed when ``key`` is unknown)."""
    full_key = full_key or key
    head, _, rest = key.partition(".")
    names = {f.name for f in dataclasses.fields(config)}
    if head not in names:
        known = sorted(names) + [f"{extra}.…" for extra in known_extra]
        raise ReplayError(f"--set {full_key}: unknown setting {head!r} (known: "
                          f"{', '.join(known)})")
    current = getattr(config, head)
    if rest:
        if not dataclasses.is_dataclass(current):
            raise ReplayError(f"--set {full_key}: {head} has no fields")
        return dataclasses.replace(config, **{head: apply_setting(current, rest, text, full_key)})
    if dataclasses.is_dataclass(current):
        raise ReplayError(f"--set {full_key}: name one of its fields ({head}.…)")
    value = _coerce(current, text, full_key)
    try:
        return dataclasses.replace(config, **{head: value})
    except (ValueError, ObjnavError) as err:  # the configuration's own checks (a range, a size)
        raise ReplayError(f"--set {full_key}={text}: {err}") from None


def parse_settings(pairs: Sequence[str]) -> tuple[tuple[str, str], ...]:
    parsed = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ReplayError(f"--set {pair}: expected KEY=VALUE")
        parsed.append((key.strip(), value.strip()))
    return tuple(parsed)
