"""Pairing the stamps of a ground truth and an estimate, as the TUM tools or evo do.

The two tools differ:

- TUM (``associate.py``, used by ``evaluate_ate.py``): every pair with
  ``|t_gt - (t_est + offset)| < max_diff`` is a candidate; candidates are taken greedily by
  increasing difference (ties by gt stamp, then est stamp), each stamp at most once; the pairs
  come out sorted by stamp. A one-to-one matching.
- evo (``sync.associate_trajectories``, nearest_time): the trajectory with fewer poses is the
  "short" one (the estimate when both are as long); each of its stamps is paired with the
  nearest stamp of the other (the first on a tie) when ``|difference| <= max_diff``, the
  offset being added to the estimate's stamps. A pose of the longer trajectory can be used
  twice.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from objnav.evaluation.errors import EvaluationError
from objnav.evaluation.trajectory import FloatArray, Trajectory

IndexArray = npt.NDArray[np.intp]

DEFAULT_MAX_DIFF_S = 0.02  # evaluate_ate.py's default (evo's is 0.01)
MIN_PAIRS = 2  # evaluate_ate.py refuses fewer


class AssociationMethod(StrEnum):
    TUM = "tum"
    EVO = "evo"


@dataclass(frozen=True, eq=False)
class Matches:
    """Index pairs into the ground truth and the estimate, in order of stamp."""

    gt_index: IndexArray
    est_index: IndexArray
    method: AssociationMethod
    max_diff_s: float
    offset_s: float

    def __len__(self) -> int:
        return int(self.gt_index.shape[0])

    def to_json(self) -> dict[str, Any]:
        return {"method": self.method.value, "max_diff_s": self.max_diff_s,
                "offset_s": self.offset_s, "pairs": len(self)}


def associate(gt: Trajectory, est: Trajectory, *, max_diff_s: float = DEFAULT_MAX_DIFF_S,
              offset_s: float = 0.0, method: AssociationMethod = AssociationMethod.TUM,
              min_pairs: int = MIN_PAIRS) -> Matches:
    """Pairs of ``gt`` and ``est`` poses; ``offset_s`` is added to the estimate's stamps."""
    if not max_diff_s > 0:
        raise EvaluationError(f"--max-diff must be positive, not {max_diff_s}")
    if method is AssociationMethod.TUM:
        gt_index, est_index = _associate_tum(gt.stamps, est.stamps, offset_s, max_diff_s)
    else:
        gt_index, est_index = _associate_evo(gt.stamps, est.stamps, offset_s, max_diff_s)
    matches = Matches(gt_index, est_index, method, max_diff_s, offset_s)
    if len(matches) < min_pairs:
        raise EvaluationError(
            f"{gt.source} and {est.source}: {len(matches)} pairs of stamps within --max-diff "
            f"{max_diff_s:g} s (offset {offset_s:g} s, {method.value} association); at least "
            f"{min_pairs} are needed (stamps {_span(gt.stamps)} and {_span(est.stamps)})")
    return matches


def _span(stamps: FloatArray) -> str:
    return f"{stamps[0]:.6f}..{stamps[-1]:.6f}" if len(stamps) else "none"


def _associate_tum(first: FloatArray, second: FloatArray, offset: float,
                   max_difference: float) -> tuple[IndexArray, IndexArray]:
    # Candidates come from a window around each second stamp (both are sorted) instead of
    # all N*M pairs; the window is a little wider than max_difference and the exact test
    # below, the tool's own expression, decides.
    shifted = second + offset
    margin = max_difference * (1.0 + 1e-9) + 1e-9
    lo = np.searchsorted(first, shifted - margin, side="left")
    hi = np.searchsorted(first, shifted + margin, side="right")
    counts = hi - lo
    b = np.repeat(np.arange(len(second)), counts)
    starts = np.repeat(lo - np.cumsum(counts) + counts, counts)
    a = starts + np.arange(int(counts.sum()))
    diff = np.abs(first[a] - (second[b] + offset))
    keep = diff < max_difference
    a, b, diff = a[keep], b[keep], diff[keep]
    # Sorting (diff, a, b) tuples: the stamps are sorted and unique, so their indices order
    # them as the stamps would.
    order = np.lexsort((b, a, diff))
    used_a = np.zeros(len(first), dtype=bool)
    used_b = np.zeros(len(second), dtype=bool)
    pairs_a: list[int] = []
    pairs_b: list[int] = []
    for i, j in zip(a[order].tolist(), b[order].tolist(), strict=True):
        if not used_a[i] and not used_b[j]:
            used_a[i] = used_b[j] = True
            pairs_a.append(i)
            pairs_b.append(j)
    result_a = np.array(pairs_a, dtype=np.intp)
    result_b = np.array(pairs_b, dtype=np.intp)
    # (a, b) tuples sorted: one-to-one and both sorted, so by a alone.
    by_stamp = np.argsort(result_a, kind="stable")
    return result_a[by_stamp], result_b[by_stamp]


def nearest_indices(stamps: FloatArray, queries: FloatArray) -> tuple[IndexArray, FloatArray]:
    """For each query, ``argmin(|stamps - query|)`` (the first on a tie) and that difference.

    ``stamps`` sorted; the same answer as numpy's argmin over the whole array, found from the
    two neighbours of each query's insertion point.
    """
    n = len(stamps)
    right = np.clip(np.searchsorted(stamps, queries, side="left"), 0, n - 1)
    left = np.clip(right - 1, 0, n - 1)
    d_left = np.abs(stamps[left] - queries)
    d_right = np.abs(stamps[right] - queries)
    take_left = d_left <= d_right
    index = np.where(take_left, left, right)
    diff = np.where(take_left, d_left, d_right)
    # Equal differences further left (equal stamps after an offset rounds them together).
    while True:
        prev = np.clip(index - 1, 0, n - 1)
        tie = (prev < index) & (np.abs(stamps[prev] - queries) == diff)
        if not tie.any():
            return index, diff
        index = np.where(tie, prev, index)


def _associate_evo(gt: FloatArray, est: FloatArray, offset: float,
                   max_diff: float) -> tuple[IndexArray, IndexArray]:
    est_longer = len(est) > len(gt)
    if est_longer:
        short, long_, long_offset = gt, est, offset
    else:
        short, long_, long_offset = est, gt, -offset
    # evo: diffs = |(stamps_2 + offset_2) - stamp_1| over the long trajectory's stamps.
    index_long, diff = nearest_indices(long_ + long_offset, short)
    keep = diff <= max_diff
    index_short = np.flatnonzero(keep).astype(np.intp)
    index_long = index_long[keep].astype(np.intp)
    if est_longer:
        return index_short, index_long
    return index_long, index_short
