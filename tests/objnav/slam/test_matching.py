"""The matcher the visual odometry calls finds what BFMatcher.knnMatch(k=2) finds, ties included."""

from __future__ import annotations

import cv2
import numpy as np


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
