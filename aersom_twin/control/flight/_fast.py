"""Small-vector helpers for the 200 Hz loop (numpy's cross/concatenate cost ~10 us per call on
3-vectors; these cost ~1 us)."""

from __future__ import annotations

import numpy as np


def cross(a, b) -> np.ndarray:
    """a x b for 3-vectors (arrays or sequences). (3,), (3,) -> (3,)."""
    a0, a1, a2 = a[0], a[1], a[2]
    b0, b1, b2 = b[0], b[1], b[2]
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))
