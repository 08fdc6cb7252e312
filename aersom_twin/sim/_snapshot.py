"""One compiled call that gathers what a snapshot of the twin holds (``TwinState``: slices of qpos,
qvel, the sites' poses, the tendons, the plant models' arrays) into one fresh float64 buffer, and
turns the free joint's quaternion into R_IB there. The snapshot's arrays are views of that buffer:
one allocation and one call instead of a dozen ``ndarray.copy`` calls (each ~0.5 us, at 200 Hz).

A ``Gather`` is built once per twin from (source array, start, length) pieces; sources are 1-D
float64 arrays whose memory stays put (MjData's, the plant models'), passed by address
(``_views.pack``), so a call unboxes no array but the plan and the output.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from aersom_twin.sim._kernels import _stamp_dependencies, quat_to_matrix
from aersom_twin.sim._views import f8c1_at, pack

_JIT = dict(cache=True, error_model="numpy")

COPY, QUAT_TO_MATRIX = 0, 1  # plan ops: copy a slice; a wxyz quaternion's slice -> a (3, 3) matrix (9 values)
OP, SOURCE, START, LENGTH, DEST, PLAN_COLUMNS = range(6)


@njit(**_JIT)
def gather_into(table, plan, out):
    """Run ``plan`` (n, PLAN_COLUMNS) int64 on the sources of ``table`` into ``out``; False if a
    quaternion was zero or non-finite (its matrix is then NaN: the caller names the error)."""
    ok = True
    for i in range(plan.shape[0]):
        src = f8c1_at(table, plan[i, SOURCE])
        s, n, d = plan[i, START], plan[i, LENGTH], plan[i, DEST]
        if plan[i, OP] == COPY:
            for j in range(n):
                out[d + j] = src[s + j]
        else:
            w, x, y, z = src[s], src[s + 1], src[s + 2], src[s + 3]
            quat_to_matrix(w, x, y, z, out[d:d + 9].reshape((3, 3)))
            if not out[d] == out[d]:
                ok = False
    return ok


class Gather:
    """Pieces of fixed arrays gathered into one new buffer per call (``take``). ``add`` returns
    the piece's slice of the buffer (a quaternion's: its 9 matrix values, row-major)."""

    def __init__(self) -> None:
        self._sources: list[np.ndarray] = []
        self._rows: list[tuple[int, int, int, int, int]] = []
        self.size = 0
        self._table: np.ndarray | None = None

    def _source(self, array: np.ndarray) -> int:
        flat = array.reshape(-1)
        if not (flat.dtype == np.float64 and np.shares_memory(flat, array) and flat.flags.c_contiguous):
            raise TypeError("a gathered source must be a contiguous float64 array (its own memory, not a copy)")
        for k, s in enumerate(self._sources):
            if s.ctypes.data == flat.ctypes.data and s.size == flat.size:
                return k
        self._sources.append(flat)
        return len(self._sources) - 1

    def add(self, array: np.ndarray, start: int, length: int, op: int = COPY) -> slice:
        """The ``length`` values of ``array`` (flattened) from ``start`` (op COPY), or the matrix of
        its wxyz quaternion at ``start`` (op QUAT_TO_MATRIX, ``length`` 4)."""
        k = self._source(array)
        if start < 0 or start + length > self._sources[k].size or length < 1 or (op == QUAT_TO_MATRIX and length != 4):
            raise ValueError(f"piece [{start}, {start + length}) of an array of {self._sources[k].size} values")
        out = 9 if op == QUAT_TO_MATRIX else length
        self._rows.append((op, k, start, length, self.size))
        self.size += out
        self._table = None
        return slice(self.size - out, self.size)

    def take(self) -> tuple[np.ndarray, bool]:
        """(a new buffer of ``size`` float64 with every piece in place, all quaternions valid)."""
        if self._table is None:
            self._table, _, self._kept = pack(tuple(self._sources), ("f8c1",) * len(self._sources))
            self._plan = np.array(self._rows, np.int64).reshape(-1, PLAN_COLUMNS)
        out = np.empty(self.size)
        ok = gather_into(self._table, self._plan, out)
        return out, ok


_HERE = Path(__file__).resolve().parent
# the inlined views and the quaternion formula are other files' code: their source joins the cache stamp
_stamp_dependencies(gather_into, [_HERE / "_views.py", _HERE / "_kernels.py"])

__all__ = ["COPY", "QUAT_TO_MATRIX", "Gather", "gather_into"]
