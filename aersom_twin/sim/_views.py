"""Records of arrays handed to the compiled loops by address: numba unboxes every array of an argument
tuple on each call (~0.15 us apiece: ~11 us for the twin's 45 arrays, once per 5 ms controller tick),
while one table of addresses costs one. ``pack`` writes a record's fields into an int64 table (one row
per field: value or address, shape, strides in bytes) and a float64 column (float scalars); inside
compiled code the ``*_at`` functions give each field back, an array as a view of the same memory with
the layout numba would have inferred from the array itself (C-contiguous, or strided for ``f8a2``).

Safety: ``pack`` checks every array's dtype, dimensions and layout against the record's declared kinds
(a mismatch raises before anything runs) and returns the arrays with the tables, so the caller keeps
them alive as long as the tables; the arrays' owners update them in place, as they did when the arrays
themselves were passed.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_JIT = dict(cache=True, error_model="numpy")

INT, FLOAT = "int", "float"  # scalar kinds; array kinds: dtype letter, layout letter, dimensions
_ARRAY_KINDS = {"f8c1": (np.float64, 1, True), "f8c2": (np.float64, 2, True), "f8c3": (np.float64, 3, True),
                "f8a2": (np.float64, 2, False), "i8c1": (np.int64, 1, True), "i4c2": (np.int32, 2, True),
                "b1c1": (np.bool_, 1, True)}
VALUE, SHAPE, STRIDES, COLUMNS = 0, 1, 4, 7  # table columns: value / address, 3 of shape, 3 of strides


def pack(values: tuple, kinds: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, tuple]:
    """(table (n, COLUMNS) int64, floats (n,) float64, the arrays kept) of the record ``values`` whose
    fields are of ``kinds`` (``INT``, ``FLOAT`` or an array kind above), in order."""
    if len(values) != len(kinds):
        raise ValueError(f"a record of {len(kinds)} fields got {len(values)} values")
    table = np.zeros((len(values), COLUMNS), np.int64)
    floats = np.zeros(len(values))
    kept = []
    for k, (v, kind) in enumerate(zip(values, kinds, strict=True)):
        if kind == INT:
            table[k, VALUE] = int(v)
        elif kind == FLOAT:
            floats[k] = float(v)
        else:
            dtype, ndim, contiguous = _ARRAY_KINDS[kind]
            if not (isinstance(v, np.ndarray) and v.dtype == dtype and v.ndim == ndim
                    and (v.flags.c_contiguous or not contiguous)):
                got = f"{v.dtype} {v.ndim}-d {'C' if v.flags.c_contiguous else 'strided'}" \
                    if isinstance(v, np.ndarray) else type(v).__name__
                raise TypeError(f"field {k} must be a {kind} array, got {got}")
            table[k, VALUE] = v.ctypes.data
            table[k, SHAPE:SHAPE + ndim] = v.shape
            table[k, STRIDES:STRIDES + ndim] = v.strides
            kept.append(v)
    return table, floats, tuple(kept)


@intrinsic
def _voidptr(typingctx, address):
    """The integer ``address`` as a void pointer (what ``numba.carray`` takes)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen


@njit(inline="always", **_JIT)
def int_at(t, k):
    return t[k, VALUE]


@njit(inline="always", **_JIT)
def f8c1_at(t, k):
    return numba.carray(_voidptr(t[k, VALUE]), (t[k, SHAPE],), np.float64)


@njit(inline="always", **_JIT)
def f8c2_at(t, k):
    return numba.carray(_voidptr(t[k, VALUE]), (t[k, SHAPE], t[k, SHAPE + 1]), np.float64)


@njit(inline="always", **_JIT)
def f8c3_at(t, k):
    return numba.carray(_voidptr(t[k, VALUE]), (t[k, SHAPE], t[k, SHAPE + 1], t[k, SHAPE + 2]), np.float64)


@njit(inline="always", **_JIT)
def f8a2_at(t, k):
    base = numba.carray(_voidptr(t[k, VALUE]), (1,), np.float64)
    return np.lib.stride_tricks.as_strided(base, (t[k, SHAPE], t[k, SHAPE + 1]), (t[k, STRIDES], t[k, STRIDES + 1]))


@njit(inline="always", **_JIT)
def i8c1_at(t, k):
    return numba.carray(_voidptr(t[k, VALUE]), (t[k, SHAPE],), np.int64)


@njit(inline="always", **_JIT)
def i4c2_at(t, k):
    return numba.carray(_voidptr(t[k, VALUE]), (t[k, SHAPE], t[k, SHAPE + 1]), np.int32)


@njit(inline="always", **_JIT)
def b1c1_at(t, k):
    return numba.carray(_voidptr(t[k, VALUE]), (t[k, SHAPE],), np.bool_)


__all__ = ["FLOAT", "INT", "pack"]
