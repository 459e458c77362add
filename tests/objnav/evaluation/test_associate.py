"""Stamp association: TUM's greedy one-to-one pairing and evo's nearest-stamp pairing, on
hand-checked cases and against the tools' algorithms written out plainly."""

from __future__ import annotations

import numpy as np
import pytest

from objnav.evaluation import AssociationMethod, EvaluationError, Trajectory, associate
from objnav.evaluation.associate import nearest_indices

TUM, EVO = AssociationMethod.TUM, AssociationMethod.EVO


def trajectory(stamps: list[float] | np.ndarray, name: str) -> Trajectory:
    n = len(stamps)
    return Trajectory(np.asarray(stamps, dtype=np.float64), np.zeros((n, 3)),
                      np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), name)


def pairs(gt: Trajectory, est: Trajectory, method: AssociationMethod, max_diff: float,
          offset: float = 0.0, min_pairs: int = 0) -> list[tuple[int, int]]:
    m = associate(gt, est, max_diff_s=max_diff, offset_s=offset, method=method, min_pairs=min_pairs)
    return list(zip(m.gt_index.tolist(), m.est_index.tolist(), strict=True))


def test_tum_is_one_to_one_and_evo_reuses_the_nearest_stamp() -> None:
    # Stamps are binary fractions, so every difference below is exact.
    gt = trajectory([10.0, 11.0], "gt")
    est = trajectory([10.25, 10.375], "est")
    # TUM candidates (< 0.7): (10.0, 10.25) 0.25, (10.0, 10.375) 0.375, (11.0, 10.375) 0.625.
    # Greedy: 0.25 taken; 0.375 refused (10.0 used); 0.625 taken.
    assert pairs(gt, est, TUM, 0.7) == [(0, 0), (1, 1)]
    # evo: as long as each other, the estimate is the short one; both its stamps are nearest
    # to 10.0, which is used twice.
    assert pairs(gt, est, EVO, 0.7) == [(0, 0), (0, 1)]


def test_evo_starts_from_the_shorter_trajectory() -> None:
    gt = trajectory([1.0, 2.0], "gt")
    est = trajectory([0.875, 1.0625, 1.875, 2.5], "est")
    # gt is shorter: each gt stamp takes its nearest estimate stamp.
    assert pairs(gt, est, EVO, 0.25) == [(0, 1), (1, 2)]
    # TUM: (1.0, 1.0625) 0.0625, (2.0, 1.875) 0.125, (1.0, 0.875) 0.125 refused.
    assert pairs(gt, est, TUM, 0.25) == [(0, 1), (1, 2)]


def test_a_difference_equal_to_max_diff_counts_for_evo_only() -> None:
    gt = trajectory([1.0, 2.0], "gt")
    est = trajectory([1.25, 2.0], "est")
    assert pairs(gt, est, TUM, 0.25) == [(1, 1)]  # |dt| < max_difference
    assert pairs(gt, est, EVO, 0.25) == [(0, 0), (1, 1)]  # |dt| <= max_diff


def test_ties_go_to_the_earlier_stamp_in_both() -> None:
    gt = trajectory([1.0, 2.0], "gt")
    est = trajectory([1.5], "est")
    assert pairs(gt, est, TUM, 1.0) == [(0, 0)]  # sorted (diff, a, b): a = 1.0 first
    assert pairs(gt, est, EVO, 1.0) == [(0, 0)]  # numpy argmin: the first minimum


def test_the_offset_is_added_to_the_estimate() -> None:
    gt = trajectory([0.0, 1.0, 2.0], "gt")
    est = trajectory([10.0, 11.0, 12.0], "est")
    for method in (TUM, EVO):
        assert pairs(gt, est, method, 0.02, offset=-10.0) == [(0, 0), (1, 1), (2, 2)]
        assert pairs(gt, est, method, 0.02, offset=0.0) == []
    # With the estimate longer, evo shifts the estimate's stamps, not the ground truth's.
    est_long = trajectory([10.0, 10.5, 11.0, 11.5], "est")
    assert pairs(gt, est_long, EVO, 0.02, offset=-10.0) == [(0, 0), (1, 2)]


def test_too_few_pairs_name_the_files_and_max_diff() -> None:
    gt = trajectory([0.0, 1.0], "ground.txt")
    est = trajectory([5.0, 6.0], "estimate.txt")
    with pytest.raises(EvaluationError) as caught:
        associate(gt, est, max_diff_s=0.02)
    message = str(caught.value)
    assert "ground.txt and estimate.txt" in message and "--max-diff 0.02 s" in message
    assert "0 pairs" in message and "\n" not in message
    with pytest.raises(EvaluationError, match="must be positive"):
        associate(gt, est, max_diff_s=0.0)


def brute_force_tum(first: np.ndarray, second: np.ndarray, offset: float,
                    max_difference: float) -> list[tuple[int, int]]:
    """associate.py's algorithm spelled out: all candidates, sorted, greedy, sorted."""
    candidates = sorted((abs(a - (b + offset)), a, b, i, j)
                        for i, a in enumerate(first.tolist()) for j, b in enumerate(second.tolist())
                        if abs(a - (b + offset)) < max_difference)
    used_first: set[int] = set()
    used_second: set[int] = set()
    matches = []
    for _, _, _, i, j in candidates:
        if i not in used_first and j not in used_second:
            used_first.add(i)
            used_second.add(j)
            matches.append((i, j))
    return sorted(matches)


def brute_force_evo(gt: np.ndarray, est: np.ndarray, offset: float,
                    max_diff: float) -> list[tuple[int, int]]:
    """evo's nearest_time association spelled out with a full argmin per stamp."""
    second_longer = len(est) > len(gt)
    short, long_ = (gt, est) if second_longer else (est, gt)
    shifted = long_ + (offset if second_longer else -offset)
    found = []
    for i, stamp in enumerate(short):
        diffs = np.abs(shifted - stamp)
        j = int(np.argmin(diffs))
        if diffs[j] <= max_diff:
            found.append((i, j) if second_longer else (j, i))
    return found


@pytest.mark.parametrize("seed", range(6))
def test_both_agree_with_the_tools_algorithms_on_random_stamps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    gt_stamps = np.unique(np.round(1305031000 + np.cumsum(rng.uniform(0.002, 0.02, 400)), 4))
    est_stamps = np.unique(np.round(1305031000 + np.cumsum(rng.uniform(0.01, 0.06, 150))
                                    + rng.normal(0, 0.004, 150), 6))
    if seed % 2:
        gt_stamps, est_stamps = est_stamps, gt_stamps  # evo's short side changes
    offset = float(rng.choice([0.0, 0.013, -0.007]))
    gt, est = trajectory(gt_stamps, "gt"), trajectory(est_stamps, "est")
    for max_diff in (0.005, 0.02, 0.1):
        assert pairs(gt, est, TUM, max_diff, offset) == brute_force_tum(gt_stamps, est_stamps,
                                                                          offset, max_diff)
        assert pairs(gt, est, EVO, max_diff, offset) == brute_force_evo(gt_stamps, est_stamps,
                                                                          offset, max_diff)


def test_nearest_indices_equals_argmin_including_ties() -> None:
    stamps = np.array([0.0, 1.0, 2.0, 3.0, 3.0 + 2**-40])
    queries = np.array([-5.0, 0.5, 1.5, 2.2, 3.0, 10.0, 1.0])
    index, diff = nearest_indices(stamps, queries)
    expected = [int(np.argmin(np.abs(stamps - q))) for q in queries]
    assert index.tolist() == expected
    np.testing.assert_array_equal(diff, [np.min(np.abs(stamps - q)) for q in queries])
