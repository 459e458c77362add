"""Differences that are floating-point rounding only.

NumPy, OpenBLAS and OpenCV pick their vector kernels by CPU (AVX2, AVX-512, ...), and kernels
of different widths round some sums and products differently. A log re-run on another kind of
CPU can therefore differ from the recording in the last bits of the numbers SLAM computes, and
only there: such a replay computed the same thing, and verify says so instead of calling it a
divergence.
"""

from __future__ import annotations

from typing import Any

# Numbers within this share of their size (or of 1, for numbers below 1) are taken to differ by
# rounding only: a 1-ulp difference is 2e-16 of the number; a rounding difference that has
# travelled through a few hundred SLAM steps stays far below 1e-9.
RELATIVE_TOLERANCE = 1e-9


def rounding_difference(logged: Any, replayed: Any) -> float | None:
    """The largest difference between two decoded messages (JSON-like values) when they differ
    only in floating-point numbers, each by less than ``RELATIVE_TOLERANCE``; None when anything
    else differs (a string, an integer, a length, a structure) or a number differs by more."""
    if isinstance(logged, float) and isinstance(replayed, float):
        if logged == replayed:
            return 0.0
        difference = abs(logged - replayed)
        scale = max(1.0, abs(logged), abs(replayed))
        return difference if difference <= RELATIVE_TOLERANCE * scale else None
    if isinstance(logged, dict) and isinstance(replayed, dict):
        if logged.keys() != replayed.keys():
            return None
        return _largest(rounding_difference(logged[k], replayed[k]) for k in logged)
    if isinstance(logged, list) and isinstance(replayed, list):
        if len(logged) != len(replayed):
            return None
        return _largest(rounding_difference(a, b) for a, b in zip(logged, replayed, strict=True))
    same = type(logged) is type(replayed) and logged == replayed
    return 0.0 if same else None


def _largest(differences: Any) -> float | None:
    largest = 0.0
    for difference in differences:
        if difference is None:
            return None
        largest = max(largest, difference)
    return largest
