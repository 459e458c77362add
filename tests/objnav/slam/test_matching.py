"""The matcher the visual odometry calls finds what BFMatcher.knnMatch(k=2) finds, ties included:
OpenCV's batchDistance, and the numpy matcher (objnav.slam.matching) and the compiled kernel
(objnav.slam.hamming_kernel) that replaced it; each comparison runs both."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from objnav.slam.matching import compiled_kernel, nearest_two, pack


def test_the_compiled_kernel_is_there_to_be_tested() -> None:
    # The test environment has numba (the slam extra): the comparisons below cover the kernel.
    assert compiled_kernel() is not None


def test_batch_distance_finds_the_two_nearest_as_knn_match_does() -> None:
    rng = np.random.default_rng(5)
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
    for trial in range(60):
        # Few distinct bytes, so that equal distances are common and the order of ties shows.
        values = 2 ** int(rng.integers(1, 9))
        query = rng.integers(0, values, size=(int(rng.integers(1, 400)), 32)).astype(np.uint8)
        train = rng.integers(0, values, size=(int(rng.integers(2, 400)), 32)).astype(np.uint8)
        if trial % 2:
            half = len(train) // 2
            train[:half] = train[half:2 * half]  # duplicates: exact ties
        distance, nearest = cv2.batchDistance(query, train, cv2.CV_32S,
                                              normType=cv2.NORM_HAMMING, K=2)
        pairs = matcher.knnMatch(query, train, k=2)
        assert [(p[0].queryIdx, p[0].trainIdx, p[1].trainIdx, p[0].distance, p[1].distance)
                for p in pairs] == [(q, int(i[0]), int(i[1]), float(d[0]), float(d[1]))
                                    for q, (i, d) in enumerate(zip(nearest, distance,
                                                                   strict=True))]


def _reference(query: np.ndarray, train: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    distance, index = cv2.batchDistance(query, train, cv2.CV_32S, normType=cv2.NORM_HAMMING, K=2)
    return distance[:, 0], distance[:, 1], index[:, 0]


def _assert_finds(query: np.ndarray, train: np.ndarray,
                  expected: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """numpy and the compiled kernel both find ``expected`` (first, second, nearest)."""
    first, second, nearest = expected
    for compiled in (False, True):
        found = nearest_two(pack(query), pack(train), compiled=compiled)
        np.testing.assert_array_equal(found.first, first)
        np.testing.assert_array_equal(found.second, second)
        np.testing.assert_array_equal(found.nearest, nearest)


def _assert_same(query: np.ndarray, train: np.ndarray) -> None:
    _assert_finds(query, train, _reference(query, train))


@pytest.mark.parametrize("seed", range(40))
def test_the_two_nearest_are_opencvs_on_descriptors_full_of_ties(seed: int) -> None:
    # Few distinct descriptors, each flipped in a few bits: many equal distances, where the
    # lower train index must come first; sizes across the query blocks' edges.
    rng = np.random.default_rng(seed)
    alphabet = rng.integers(0, 256, (int(rng.integers(1, 5)), 32), dtype=np.uint8)
    def draw(count: int) -> np.ndarray:
        flips = np.packbits(rng.random((count, 256)) < rng.uniform(0.0, 0.05), axis=1)
        return alphabet[rng.integers(0, len(alphabet), count)] ^ flips
    query, train = draw(int(rng.integers(1, 400))), draw(int(rng.integers(2, 300)))
    _assert_same(query, train)


def test_distances_of_256_and_0_and_identical_rows_are_exact() -> None:
    # 256 bits apart would wrap to 0 in 8 bits: the matcher counts those queries again.
    rng = np.random.default_rng(7)
    train = rng.integers(0, 256, (50, 32), dtype=np.uint8)
    query = np.vstack([~train[:5], train[5:10], ~train[:3] ^ np.uint8(1), train[[0, 0, 1]]])
    train = np.vstack([train, train[:2]])  # duplicates: equal minima at two indices
    _assert_same(query, train)
    opposite = np.vstack([np.zeros(32, np.uint8), np.full(32, 255, np.uint8)])
    for compiled in (False, True):
        found = nearest_two(pack(opposite[:1]), pack(opposite[::-1]), compiled=compiled)
        assert (found.first.tolist(), found.second.tolist(), found.nearest.tolist()) == (
            [0], [256], [1])
        found = nearest_two(pack(opposite[1:]), pack(np.vstack([opposite[0], opposite[0]])),
                            compiled=compiled)
        assert (found.first.tolist(), found.second.tolist(), found.nearest.tolist()) == (
            [256], [256], [0])
    _assert_same(opposite[1:], np.vstack([opposite[0], opposite[0]]))


def test_random_orb_sized_descriptors_and_other_widths() -> None:
    rng = np.random.default_rng(3)
    _assert_same(rng.integers(0, 256, (600, 32), dtype=np.uint8),
                 rng.integers(0, 256, (550, 32), dtype=np.uint8))
    # A width that is not a whole number of words is padded with zeros.
    _assert_same(rng.integers(0, 256, (70, 13), dtype=np.uint8),
                 rng.integers(0, 256, (20, 13), dtype=np.uint8))
    # Wider than 4 words (distances past 255) count in 16 bits.
    wide = rng.integers(0, 256, (40, 64), dtype=np.uint8)
    _assert_same(np.vstack([wide[:20], ~wide[:5]]), wide)


def test_a_single_train_descriptor_and_mismatched_widths_are_refused() -> None:
    one = pack(np.zeros((1, 32), dtype=np.uint8))
    with pytest.raises(ValueError, match="at least 2"):
        nearest_two(one, one)
    with pytest.raises(ValueError, match="words"):
        nearest_two(pack(np.zeros((3, 32), dtype=np.uint8)), pack(np.zeros((3, 16), np.uint8)))


def _first_numpy_matcher(query: np.ndarray, train: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first numpy matcher's computation (blocks of 128 queries, each word's XOR with the
    query word broadcast down its column), in 64-bit sums: the faster one must change nothing."""
    rows, columns = pack(query).rows, pack(train).columns
    first, second, nearest = [], [], []
    for start in range(0, len(rows), 128):
        block = rows[start:start + 128]
        d = np.zeros((len(block), columns.shape[1]), dtype=np.int64)
        for word in range(columns.shape[0]):
            d += np.bitwise_count(np.bitwise_xor(block[:, word:word + 1], columns[word]))
        best = d.argmin(axis=1)
        index = np.arange(len(block))
        first.append(d[index, best])
        nearest.append(best)
        d[index, best] = np.iinfo(d.dtype).max
        second.append(d.min(axis=1))
    return np.concatenate(first), np.concatenate(second), np.concatenate(nearest)


@pytest.mark.parametrize("seed", range(12))
def test_the_matcher_finds_what_its_first_version_found_across_block_edges(seed: int) -> None:
    # Frames of up to 2500 keypoints (640x480 has 2400): several of the 1024-query blocks, the
    # last one partial; few distinct descriptors with few flipped bits, so ties abound.
    rng = np.random.default_rng(100 + seed)
    alphabet = rng.integers(0, 256, (int(rng.integers(1, 6)), 32), dtype=np.uint8)
    def draw(count: int) -> np.ndarray:
        flips = np.packbits(rng.random((count, 256)) < rng.uniform(0.0, 0.08), axis=1)
        return alphabet[rng.integers(0, len(alphabet), count)] ^ flips
    query, train = draw(int(rng.integers(1000, 2500))), draw(int(rng.integers(2, 700)))
    first, second, nearest = _first_numpy_matcher(query, train)
    np.testing.assert_array_equal(nearest, _reference(query, train)[2])
    _assert_finds(query, train, (first, second, nearest))


def test_the_compiled_matcher_can_be_turned_off(monkeypatch: pytest.MonkeyPatch) -> None:
    compiled_kernel.cache_clear()
    monkeypatch.setenv("OBJNAV_COMPILED_MATCHER", "0")
    try:
        assert compiled_kernel() is None
        rng = np.random.default_rng(11)
        _assert_same(rng.integers(0, 256, (50, 32), dtype=np.uint8),
                     rng.integers(0, 256, (40, 32), dtype=np.uint8))
    finally:
        compiled_kernel.cache_clear()
