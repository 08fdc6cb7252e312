"""Turbulence generation: Dryden forming filters and first-order Gauss-Markov, discretised exactly.

Per axis (u along the mean wind, v lateral, w vertical) a linear filter driven by unit white noise:

* Gauss-Markov and Dryden u: H(s) = sigma sqrt(2 T) / (1 + T s), one-sided PSD 4 sigma^2 T / (1 + (2 pi f T)^2).
* Dryden v, w (MIL-F-8785C): H(s) = sigma sqrt(T) (1 + sqrt(3) T s) / (1 + T s)^2,
  one-sided PSD 2 sigma^2 T (1 + 3 (2 pi f T)^2) / (1 + (2 pi f T)^2)^2.

with T = L / V (Taylor: the frozen field passes at the advection speed V) for Dryden, T = tau for
Gauss-Markov. Both have variance sigma^2 and corner frequency 1 / (2 pi T). The discretisation is exact
for the sampling step (first order: x <- a x + sigma sqrt(1 - a^2) n; second order: Van Loan's matrix
exponential), and the first state is drawn from the stationary covariance, so the series is stationary
from its first sample. Randomness only from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.linalg import expm, solve_continuous_lyapunov

from aersom_twin.aero.coefficients import _JIT


def _psd_factor(a: np.ndarray) -> np.ndarray:
    """A matrix square root F (F F^T = a) of a symmetric positive semi-definite matrix (zero modes allowed)."""
    w, v = np.linalg.eigh(0.5 * (a + a.T))
    return v * np.sqrt(np.clip(w, 0.0, None))


def discrete_filters(kinds: tuple[str, str, str], sigma: np.ndarray, T: np.ndarray, dt_s: float):
    """Per-axis exact discrete filters: ``Phi`` (3, 2, 2), ``G`` (3, 2, 2) noise factor, ``C`` (3, 2) output,
    ``P0`` (3, 2, 2) stationary covariance factor. ``kinds`` per axis: 'first' or 'second' order; an axis
    with sigma 0 stays 0."""
    Phi, G, C, P0 = np.zeros((3, 2, 2)), np.zeros((3, 2, 2)), np.zeros((3, 2)), np.zeros((3, 2, 2))
    for k in range(3):
        if not sigma[k] > 0.0:
            continue
        if kinds[k] == "first":  # the state is the output itself
            a = math.exp(-dt_s / T[k])
            Phi[k, 0, 0], G[k, 0, 0], C[k, 0], P0[k, 0, 0] = a, sigma[k] * math.sqrt(1.0 - a * a), 1.0, sigma[k]
            continue
        t = T[k]
        A = np.array([[0.0, 1.0], [-1.0 / t**2, -2.0 / t]])
        B = np.array([[0.0], [1.0]])
        K = sigma[k] * math.sqrt(t)
        C[k] = K / t**2 * np.array([1.0, math.sqrt(3.0) * t])
        M = np.zeros((4, 4))
        M[:2, :2], M[:2, 2:], M[2:, 2:] = -A, B @ B.T, A.T
        E = expm(M * dt_s)  # Van Loan (1978): Phi = E22^T, Q = Phi E12
        Phi[k] = E[2:, 2:].T
        G[k] = _psd_factor(Phi[k] @ E[:2, 2:])
        P0[k] = _psd_factor(solve_continuous_lyapunov(A, -B @ B.T))
    return Phi, G, C, P0


@njit(**_JIT)
def run_filters(Phi, G, C, x, normals, R_IW, out):
    """Advance the states ``x`` (3, 2) through ``normals.shape[0]`` samples, writing each output rotated
    from wind axes to I by ``R_IW`` (3, 3) into ``out`` (n, 3). ``normals`` (n, 3, 2) standard normal."""
    y = np.empty(3)
    for n in range(normals.shape[0]):
        for k in range(3):
            x0 = Phi[k, 0, 0] * x[k, 0] + Phi[k, 0, 1] * x[k, 1] + G[k, 0, 0] * normals[n, k, 0] \
                + G[k, 0, 1] * normals[n, k, 1]
            x1 = Phi[k, 1, 0] * x[k, 0] + Phi[k, 1, 1] * x[k, 1] + G[k, 1, 0] * normals[n, k, 0] \
                + G[k, 1, 1] * normals[n, k, 1]
            x[k, 0] = x0
            x[k, 1] = x1
            y[k] = C[k, 0] * x0 + C[k, 1] * x1
        for i in range(3):
            out[n, i] = R_IW[i, 0] * y[0] + R_IW[i, 1] * y[1] + R_IW[i, 2] * y[2]


class TurbulenceGenerator:
    """Stationary turbulence samples every ``dt_s`` (in I), drawn in fixed chunks from ``rng`` so the series
    depends only on the seed, never on how it is read."""

    def __init__(self, kinds: tuple[str, str, str], sigma, T, dt_s: float, R_IW: np.ndarray,
                 rng: np.random.Generator, chunk: int = 1024) -> None:
        sigma, T = np.asarray(sigma, float), np.asarray(T, float)
        self.dt_s, self.chunk, self._rng = float(dt_s), int(chunk), rng
        self._Phi, self._G, self._C, P0 = discrete_filters(kinds, sigma, T, dt_s)
        self._R = np.ascontiguousarray(R_IW, dtype=float)
        self._x = np.einsum("kij,kj->ki", P0, rng.standard_normal((3, 2)))
        self._first = True

    def next_chunk(self) -> np.ndarray:
        """The next ``chunk`` samples (chunk, 3) (m/s, I); the first chunk starts with the initial state."""
        out = np.empty((self.chunk, 3))
        start = 0
        if self._first:  # sample 0 is the stationary initial state itself
            y = np.einsum("ki,ki->k", self._C, self._x)
            out[0] = self._R @ y
            start, self._first = 1, False
        normals = self._rng.standard_normal((self.chunk - start, 3, 2))
        run_filters(self._Phi, self._G, self._C, self._x, normals, self._R, out[start:])
        return out
