"""Argument types shared by the commands: every number is checked here, once, when the command
line is parsed: finite, within its range, and the range named in the error."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TypeAlias

# The subcommand table each command module registers its commands in.
Commands: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"

# Limits the commands share. They are far beyond any real use and well below what would
# exhaust memory or overflow the C and numpy types the numbers end up in.
MAX_SEED = 2**32 - 1  # numpy and PyBullet seeds
MAX_IMAGE_SIDE = 4096  # pixels; a 4096x4096 RGB-D frame is ~80 MB
MAX_DURATION_S = 7 * 24 * 3600.0  # one week of log or sim time
MAX_RATE_HZ = 1000.0
MAX_COUNT = 10**9
MAX_WORKERS = 1024
# Times from the log start, or UNIX seconds (objnav log cat, replay --start): up to year 2286.
MAX_TIME_S = 1e10
MAX_SIZE_BYTES = 1024**3


def _describe(low: float, high: float, low_open: bool, high_open: bool) -> str:
    left, right = "(" if low_open else "[", ")" if high_open else "]"
    return f"{left}{low:g}, {high:g}{right}"


def finite_float(low: float, high: float, *, low_open: bool = False, high_open: bool = False,
                 what: str = "a number") -> Callable[[str], float]:
    """A finite float within [low, high] (ends open as asked)."""
    interval = _describe(low, high, low_open, high_open)

    def parse(value: str) -> float:
        try:
            number = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{value!r} is not {what}") from None
        if not math.isfinite(number):
            raise argparse.ArgumentTypeError(f"{value!r} is not finite (must be in {interval})")
        if (number < low or number > high or (low_open and number == low)
                or (high_open and number == high)):
            raise argparse.ArgumentTypeError(f"{value} is out of range (must be in {interval})")
        return number

    parse.__name__ = what  # argparse names the type in some of its own messages
    return parse


def bounded_int(low: int, high: int, *, what: str = "an integer") -> Callable[[str], int]:
    """An integer within [low, high]."""

    def parse(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{value!r} is not {what}") from None
        if not low <= number <= high:
            raise argparse.ArgumentTypeError(f"{value} is out of range (must be in "
                                             f"{low}..{high})")
        return number

    parse.__name__ = what
    return parse


positive_float = finite_float(0.0, 1e9, low_open=True)
positive_int = bounded_int(1, MAX_COUNT)
count = bounded_int(0, MAX_COUNT)
seed = bounded_int(0, MAX_SEED, what="a seed")
image_side = bounded_int(1, MAX_IMAGE_SIDE, what="a number of pixels")
duration = finite_float(0.0, MAX_DURATION_S, low_open=True, what="a time in seconds")
rate = finite_float(0.0, MAX_RATE_HZ, low_open=True, what="a rate in Hz")
field_of_view = finite_float(0.0, math.pi, low_open=True, high_open=True, what="an angle in rad")
seconds = finite_float(0.0, MAX_TIME_S, what="a time in seconds")
workers = bounded_int(1, MAX_WORKERS, what="a number of workers")


def size_bytes(value: str) -> int:
    """A size such as 4194304, 4096K, 4M or 1G."""
    units = {"k": 1024, "m": 1024**2, "g": 1024**3}
    text = value.strip().lower().removesuffix("ib").removesuffix("b")
    factor = 1
    if text and text[-1] in units:
        factor = units[text[-1]]
        text = text[:-1]
    try:
        number = float(text) * factor
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not a size (e.g. 4M)") from None
    if not math.isfinite(number) or not 1 <= number <= MAX_SIZE_BYTES:
        raise argparse.ArgumentTypeError(f"{value} is out of range (must be in 1 byte.."
                                         f"{MAX_SIZE_BYTES // 1024**3}G)")
    return int(number)


def target_class(value: str) -> str:
    """A COCO class name: the vocabulary of detections, scenes and the semantic model."""
    import difflib

    from objnav.coco import COCO_CLASSES, is_coco_class

    if is_coco_class(value):
        return value
    close = difflib.get_close_matches(value, COCO_CLASSES, n=1)
    hint = f"did you mean {close[0]!r}?" if close else "e.g. cup, keyboard, 'teddy bear'"
    raise argparse.ArgumentTypeError(f"{value!r} is not a COCO class ({hint})")


def target_list(value: str) -> str:
    """Comma-separated COCO classes, each checked (kept as the text the command splits)."""
    for name in (part.strip() for part in value.split(",")):
        if name:
            target_class(name)
    return value


def topic_name(value: str) -> str:
    """A topic as the log names it: with its leading slash, added where it was left out
    (``groundtruth`` is ``/groundtruth``, as evo's bag mode and ``ros2 topic`` take it;
    ``/tf:PARENT:CHILD`` specs are topics too)."""
    name = value.strip()
    if not name or name == "/":
        raise argparse.ArgumentTypeError(f"{value!r} is not a topic name")
    return name if name.startswith("/") else f"/{name}"


def add_json_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """--json: the command's report as one JSON document on stdout instead of text."""
    parser.add_argument("--json", action="store_true",
                        help=f"print {what} as one JSON document instead of text")
