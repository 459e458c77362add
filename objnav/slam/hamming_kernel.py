"""The matcher's compiled kernel (numba): the two nearest train descriptors of each query, for
descriptors of four 64-bit words (ORB's 32 bytes), XOR and hardware popcount in one pass.

Imported only through ``objnav.slam.matching.compiled_kernel`` (numba is the ``slam`` extra's);
the functions are compiled for their one signature when this module is imported, or read from
numba's cache after the first time, so that no frame pays for compiling.

numpy writes each word's XOR to memory and counts it in another pass; here a query's distances
to all train descriptors are summed in registers (LLVM vectorises the popcount on AVX2) into
one row, whose minimum is taken in the same pass; the nearest is the first index holding it
(the lower of equal distances, as OpenCV's insertion keeps them) and the second nearest the
minimum of the row without that index (equal to the first where two tie).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

# A sum of at most 256 bits: far below this in 32 bits.
_FAR = 1 << 30


def _popcount_of(typingctx: Any, value: Any) -> Any:
    """LLVM's ctpop of a 64-bit word (numba has no popcount of its own)."""
    signature = types.uint64(types.uint64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.ctpop(args[0])

    return signature, codegen


_popcount: Any = intrinsic(_popcount_of)


@njit("void(uint64[:, ::1], uint64[:, ::1], int32[::1], int32[::1], intp[::1])",  # type: ignore[untyped-decorator]
      cache=True, nogil=True, boundscheck=False)
def nearest_two_4(rows: Any, columns: Any, first: Any, second: Any, nearest: Any) -> None:
    """rows: (N, 4) query words; columns: (4, M) train words, M >= 2; the results into first,
    second and nearest (N each)."""
    count = rows.shape[0]
    size = columns.shape[1]
    distance = np.empty(size, np.uint32)
    c0, c1, c2, c3 = columns[0], columns[1], columns[2], columns[3]
    for i in range(count):
        q0, q1, q2, q3 = rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3]
        best = np.uint32(_FAR)
        for j in range(size):
            d = np.uint32(_popcount(q0 ^ c0[j]) + _popcount(q1 ^ c1[j])
                          + _popcount(q2 ^ c2[j]) + _popcount(q3 ^ c3[j]))
            distance[j] = d
            best = min(best, d)
        index = 0
        while distance[index] != best:
            index += 1
        runner_up = np.uint32(_FAR)
        for j in range(index):
            runner_up = min(runner_up, distance[j])
        for j in range(index + 1, size):
            runner_up = min(runner_up, distance[j])
        first[i] = best
        second[i] = runner_up
        nearest[i] = index
