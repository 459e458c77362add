"""Brute-force Hamming matching of binary descriptors (ORB's): the two nearest train descriptors
of each query, exactly as ``cv2.batchDistance(query, train, cv2.CV_32S, normType=NORM_HAMMING,
K=2)`` finds them (equal distances: the lower train index first).

OpenCV computes the distances pair by pair, one call per pair; here numpy does it a block of
queries against all train descriptors at a time, on 64-bit words (XOR and a hardware
popcount): 1.4 times as fast at ORB's 32 bytes when measured first, as fast on a later, busier
machine (docs/architecture.md); matching is most of the SLAM's time per frame. The train side
is packed once per keyframe (``pack``) and reused on every frame that matches against it.

A block holds a whole frame's keypoints (up to 1024): fewer, larger numpy calls. Each word's
XOR copies the query word across its row first and XORs the train word in place: numpy's XOR
with a column broadcast along the row (a zero inner stride) is slower than a broadcast copy
followed by an XOR of two rows that both run contiguously (0.66 against 0.76 ns a pair and
word here). Together 15 % less time on a sim episode's calls timed alone, 6 % within the
episode; the same distances.

Where numba is installed (the ``slam`` extra), ORB's 4-word descriptors go to a compiled kernel
(``objnav.slam.hamming_kernel``) that finds the same two nearest, ties included, 3.7 times as
fast on a sim episode's calls; numpy does the other widths, and all of them where numba is
missing or ``OBJNAV_COMPILED_MATCHER=0`` is set. The results do not depend on which runs.
"""

from __future__ import annotations

import functools
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

# Queries per block: a frame's keypoints at 320x240 (600) and 640x480 (2400 in three blocks);
# larger blocks were faster than ones whose scratch (block x train words) fits the L2 cache.
_BLOCK = 1024
_WORD_BYTES = 8


@dataclass(frozen=True)
class Packed:
    """Descriptors as 64-bit words, zero-padded to whole words (zeros XOR to zero: the
    distances do not change)."""

    rows: npt.NDArray[np.uint64]  # (N, W): a descriptor a row, for the query side
    columns: npt.NDArray[np.uint64]  # (W, N): a word a row, for the train side

    def __len__(self) -> int:
        return int(self.rows.shape[0])


@dataclass(frozen=True)
class NearestTwo:
    """Per query: the nearest train descriptor's distance and index, and the second nearest's
    distance (equal to the first where two train descriptors tie)."""

    first: npt.NDArray[np.int32]
    second: npt.NDArray[np.int32]
    nearest: npt.NDArray[np.intp]


def pack(descriptors: npt.NDArray[np.uint8]) -> Packed:
    """(N, B) uint8 descriptors as (N, ceil(B / 8)) 64-bit words and their transpose."""
    count, width = descriptors.shape
    words = -(-width // _WORD_BYTES)
    padded = np.zeros((count, words * _WORD_BYTES), dtype=np.uint8)
    padded[:, :width] = descriptors
    rows = padded.view(np.uint64).reshape(count, words)
    return Packed(rows, np.ascontiguousarray(rows.T))


Kernel = Callable[[npt.NDArray[np.uint64], npt.NDArray[np.uint64], npt.NDArray[np.int32],
                   npt.NDArray[np.int32], npt.NDArray[np.intp]], None]


@functools.cache
def compiled_kernel() -> Kernel | None:
    """The compiled 4-word kernel, compiled or read from numba's cache on the first call (the
    visual odometry calls this when it is made, so that no frame waits for it); None without
    numba or with OBJNAV_COMPILED_MATCHER=0."""
    if os.environ.get("OBJNAV_COMPILED_MATCHER", "1") == "0":
        return None
    try:
        from objnav.slam.hamming_kernel import nearest_two_4
    except ImportError:
        return None
    except Exception as error:  # a numba that cannot compile here: numpy finds the same matches
        warnings.warn(f"objnav: the compiled descriptor matcher is unavailable ({error}); "
                      f"matching in numpy", RuntimeWarning, stacklevel=2)
        return None
    kernel: Kernel = nearest_two_4
    return kernel


def nearest_two(query: Packed, train: Packed, *, compiled: bool = True) -> NearestTwo:
    """The two nearest train descriptors of each query by Hamming distance; train needs at
    least two descriptors, and as many bytes per descriptor as the query. ``compiled``: use
    the compiled kernel where there is one (False: numpy; the same results)."""
    count, size = len(query), len(train)
    if size < 2:
        raise ValueError(f"nearest_two needs at least 2 train descriptors, got {size}")
    if query.rows.shape[1] != train.columns.shape[0]:
        raise ValueError(f"query descriptors have {query.rows.shape[1]} words, train "
                         f"{train.columns.shape[0]}")
    first = np.empty(count, dtype=np.int32)
    second = np.empty(count, dtype=np.int32)
    nearest = np.empty(count, dtype=np.intp)
    kernel = compiled_kernel() if compiled and train.columns.shape[0] == 4 else None
    if kernel is not None:
        kernel(np.ascontiguousarray(query.rows), np.ascontiguousarray(train.columns), first,
               second, nearest)
        return NearestTwo(first, second, nearest)
    block = min(_BLOCK, max(count, 1))
    words = train.columns.shape[0]
    # 8 bits hold the distances up to 4 words but 256 (ORB's 32 bytes); wider ones take 16.
    narrow = words <= 4
    distance = np.empty((block, size), dtype=np.uint8 if narrow else np.uint16)
    bits = np.empty((block, size), dtype=np.uint64)
    ones = np.empty((block, size), dtype=np.uint8)
    for start in range(0, count, block):
        stop = min(count, start + block)
        _block(query.rows[start:stop], train.columns, distance, bits, ones,
               first[start:stop], second[start:stop], nearest[start:stop])
    # 8-bit sums wrap a distance of 256 to 0, and 0 is then that query's minimum: the queries
    # with a nearest at 0 are counted again in 16 bits (identical descriptors are rare).
    again = np.flatnonzero(first == 0) if narrow and words == 4 else np.zeros(0, np.intp)
    if again.size:
        n = len(again)
        wide = (np.empty(n, dtype=np.int32), np.empty(n, dtype=np.int32),
                np.empty(n, dtype=np.intp))
        _block(query.rows[again], train.columns, np.empty((n, size), dtype=np.uint16),
               np.empty((n, size), dtype=np.uint64), np.empty((n, size), dtype=np.uint8), *wide)
        first[again], second[again], nearest[again] = wide
    return NearestTwo(first, second, nearest)


def _block(rows: npt.NDArray[np.uint64], columns: npt.NDArray[np.uint64],
           distance: npt.NDArray[np.uint8] | npt.NDArray[np.uint16], bits: npt.NDArray[np.uint64],
           ones: npt.NDArray[np.uint8], first: npt.NDArray[np.int32],
           second: npt.NDArray[np.int32], nearest: npt.NDArray[np.intp]) -> None:
    """The two nearest of each row of ``rows`` into first, second and nearest; distance, bits
    and ones are scratch of at least len(rows) rows."""
    n = len(rows)
    d, x, c = distance[:n], bits[:n], ones[:n]
    for word in range(columns.shape[0]):
        np.copyto(x, rows[:, word:word + 1])
        np.bitwise_xor(x, columns[word], out=x)
        if word == 0 and d.dtype == np.uint8:
            np.bitwise_count(x, out=d)
        elif word == 0:
            np.bitwise_count(x, out=c)
            d[...] = c
        else:
            np.bitwise_count(x, out=c)
            np.add(d, c, out=d)
    # argmin keeps the first of equal minima: the lower index, as OpenCV's insertion does.
    best = d.argmin(axis=1)
    index = np.arange(n)
    nearest[:] = best
    first[:] = d[index, best]
    d[index, best] = np.iinfo(d.dtype).max
    second[:] = d.min(axis=1)
