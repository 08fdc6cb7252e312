"""Compiled per-point loops of the NURBS fit and evaluation (numba, nopython, cached on disk): the
tensor-product basis of Eq.PointCloud.1 at many scattered (u, v), summed into the least-squares
Gram blocks of ``_fit`` or into the homogeneous point and its derivatives of ``_nurbs``. The same
arithmetic as ``_bspline.basis_functions`` (Piegl & Tiller A2.2 and the derivative formula), one
point at a time, so that nothing of size N x (p+1)(q+1) is ever stored. Imports numpy and numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

_JIT = dict(cache=True, error_model="numpy")  # IEEE division (inf/nan), as numpy arrays give
# Per-point helpers inlined into their loops: a call passing arrays costs numba a reference count
# update per array, which took half of a foot-point pass (60 -> 34 ms on 100k points).
_INLINE = dict(_JIT, inline="always")


@njit(**_INLINE)
def _span(knots, p, n_ctrl, u):
    """Knot span i (p <= i <= n_ctrl - 1): the last with knots[i] <= u, clipped (``find_span``; NaN
    gives the last span, as ``np.searchsorted`` does). Guessed as if the inner knots were uniform,
    then walked to the right one: exact for any knots, at once for the fit's uniform ones (a
    binary search's mispredicted branches cost ~40 ns a point)."""
    if not u == u:
        return n_ctrl - 1
    lo, hi = knots[p], knots[n_ctrl]
    f = (u - lo) / (hi - lo) * (n_ctrl - p) if hi > lo else 0.0
    s = p if f < 0.0 else (n_ctrl - 1 if f >= n_ctrl - p else p + int(f))
    while s < n_ctrl - 1 and knots[s + 1] <= u:
        s += 1
    while s > p and knots[s] > u:
        s -= 1
    return s


@njit(**_INLINE)
def _basis(knots, p, span, u, N, dN, left, right, lower, derivative):
    """The p+1 non-zero basis values at u into N (p+1,), their derivatives into dN when
    ``derivative``; left, right (p+1,) and lower (p,) are scratch."""
    N[0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = 0.0
        for r in range(j):
            temp = N[r] / (right[r + 1] + left[j - r])
            N[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        N[j] = saved
        if j == p - 1:
            for r in range(p):
                lower[r] = N[r]
    if not derivative:
        return
    if p == 1:
        lower[0] = 1.0
    for k in range(p + 1):
        i = span - p + k
        d = 0.0
        # a zero knot difference only meets a basis function that is itself zero: its term is 0
        if k >= 1:
            den = knots[i + p] - knots[i]
            if den != 0.0:
                d += p * lower[k - 1] / den
        if k <= p - 1:
            den = knots[i + p + 1] - knots[i + 1]
            if den != 0.0:
                d -= p * lower[k] / den
        dN[k] = d


def band_width(p: int, q: int, nu: int, nv: int) -> int:
    """Upper bandwidth of the fit's normal matrix over the row-major net (index i nv + j): the basis
    couples |di| <= p, |dj| <= q; the thin-plate energy |di| <= 2 (or 1 with |dj| <= 1)."""
    return max(p * nv + q, 2 * nv if nu > 2 else nv + 1, 2 if nv > 2 else 1)


@njit(**_JIT)
def gram_banded(ku, kv, p, q, nu, nv, bw, uv, X, keep):
    """A^T A of the tensor-product basis matrix A over the points m with ``keep[m]``, in upper
    banded form abT (nu nv, bw + 1), abT[J, bw + I - J] = (A^T A)[I, J] for J - bw <= I <= J, and
    A^T X (nu nv, 3); control point (i, j) is unknown i nv + j. uv (M, 2), X (M, 3), keep (M,) bool.
    Returned as its transpose abT (bw + 1 columns, ``banded_cholesky_solve``'s storage).

    Points of one knot cell (span pair) share their (p+1)(q+1) unknowns: each point's products are
    summed into its cell's dense upper triangle (contiguous, cache-resident), and the cells are
    added into the band once at the end (half the time of scattering every point into the band)."""
    n = nu * nv
    k = (p + 1) * (q + 1)
    cu, cv = nu - p, nv - q  # knot cells: spans p..nu-1 by q..nv-1
    cell_tt = np.zeros((cu * cv, k * (k + 1) // 2))  # per cell: sum t_i t_j, i <= j, column by column
    cell_tx = np.zeros((cu * cv, k, 3))  # per cell: sum t_j x
    Nu = np.empty(p + 1)
    Nv = np.empty(q + 1)
    dummy_u = np.empty(p + 1)
    dummy_v = np.empty(q + 1)
    lu_, ru_, wu_ = np.empty(p + 1), np.empty(p + 1), np.empty(max(p, 1))
    lv_, rv_, wv_ = np.empty(q + 1), np.empty(q + 1), np.empty(max(q, 1))
    t = np.empty(k)
    for m in range(uv.shape[0]):
        if not keep[m]:
            continue
        u, v = uv[m, 0], uv[m, 1]
        su = _span(ku, p, nu, u)
        sv = _span(kv, q, nv, v)
        _basis(ku, p, su, u, Nu, dummy_u, lu_, ru_, wu_, False)
        _basis(kv, q, sv, v, Nv, dummy_v, lv_, rv_, wv_, False)
        for a in range(p + 1):
            for b in range(q + 1):
                t[a * (q + 1) + b] = Nu[a] * Nv[b]
        c = (su - p) * cv + (sv - q)
        tt = cell_tt[c]
        o = 0
        for j in range(k):
            tj = t[j]
            for i in range(j + 1):
                tt[o + i] += t[i] * tj
            o += j + 1
        x0, x1, x2 = X[m, 0], X[m, 1], X[m, 2]
        tx = cell_tx[c]
        for j in range(k):
            tx[j, 0] += t[j] * x0
            tx[j, 1] += t[j] * x1
            tx[j, 2] += t[j] * x2
    abT = np.zeros((n, bw + 1))
    AtX = np.zeros((n, 3))
    idx = np.empty(k, dtype=np.int64)
    for ci in range(cu):
        for cj in range(cv):
            c = ci * cv + cj
            base = ci * nv + cj
            for a in range(p + 1):
                for b in range(q + 1):
                    idx[a * (q + 1) + b] = base + a * nv + b
            # idx increases with the local index, so column J = idx[j] >= row I = idx[i] for j >= i
            tt = cell_tt[c]
            o = 0
            for j in range(k):
                J = idx[j]
                for i in range(j + 1):
                    abT[J, bw + idx[i] - J] += tt[o + i]
                o += j + 1
                AtX[J, 0] += cell_tx[c, j, 0]
                AtX[J, 1] += cell_tx[c, j, 1]
                AtX[J, 2] += cell_tx[c, j, 2]
    return abT, AtX


@njit(**_JIT)
def homogeneous_sums(ku, kv, p, q, Pw, u, v, derivative):
    """sum_ij N_i(u) M_j(v) Pw_ij for each (u[m], v[m]), (M, 4), and with ``derivative`` its u and
    v derivatives (M, 4) each (else (0, 4) arrays). Pw (nu, nv, 4) homogeneous control points."""
    nu, nv = Pw.shape[0], Pw.shape[1]
    M = u.shape[0]
    Aw = np.zeros((M, 4))
    Au = np.zeros((M if derivative else 0, 4))
    Av = np.zeros((M if derivative else 0, 4))
    Nu, dNu = np.empty(p + 1), np.zeros(p + 1)
    Nv, dNv = np.empty(q + 1), np.zeros(q + 1)
    lu_, ru_, wu_ = np.empty(p + 1), np.empty(p + 1), np.empty(max(p, 1))
    lv_, rv_, wv_ = np.empty(q + 1), np.empty(q + 1), np.empty(max(q, 1))
    for m in range(M):
        su = _span(ku, p, nu, u[m])
        sv = _span(kv, q, nv, v[m])
        _basis(ku, p, su, u[m], Nu, dNu, lu_, ru_, wu_, derivative)
        _basis(kv, q, sv, v[m], Nv, dNv, lv_, rv_, wv_, derivative)
        i0, j0 = su - p, sv - q
        for a in range(p + 1):
            for b in range(q + 1):
                w = Nu[a] * Nv[b]
                for c in range(4):
                    Aw[m, c] += w * Pw[i0 + a, j0 + b, c]
                if derivative:
                    wu = dNu[a] * Nv[b]
                    wv = Nu[a] * dNv[b]
                    for c in range(4):
                        Au[m, c] += wu * Pw[i0 + a, j0 + b, c]
                        Av[m, c] += wv * Pw[i0 + a, j0 + b, c]
    return Aw, Au, Av


@njit(**_INLINE)
def _point_derivatives(ku, kv, p, q, Pw, u, v, Nu, dNu, Nv, dNv, lu_, ru_, wu_, lv_, rv_, wv_, acc, out):
    """S, S_u, S_v at one (u, v) into out[0], out[1], out[2] (3,) each (quotient rule on the
    homogeneous sums); acc (3, 4) scratch."""
    nu, nv = Pw.shape[0], Pw.shape[1]
    su = _span(ku, p, nu, u)
    sv = _span(kv, q, nv, v)
    _basis(ku, p, su, u, Nu, dNu, lu_, ru_, wu_, True)
    _basis(kv, q, sv, v, Nv, dNv, lv_, rv_, wv_, True)
    i0, j0 = su - p, sv - q
    acc[:] = 0.0
    A, Au, Av = acc[0], acc[1], acc[2]
    for a in range(p + 1):
        for b in range(q + 1):
            w, wu, wv = Nu[a] * Nv[b], dNu[a] * Nv[b], Nu[a] * dNv[b]
            for c in range(4):
                P = Pw[i0 + a, j0 + b, c]
                A[c] += w * P
                Au[c] += wu * P
                Av[c] += wv * P
    for c in range(3):
        S = A[c] / A[3]
        out[0, c] = S
        out[1, c] = (Au[c] - Au[3] * S) / A[3]
        out[2, c] = (Av[c] - Av[3] * S) / A[3]


@njit(**_JIT)
def foot_points(ku, kv, p, q, Pw, X, uv, iterations, dist):
    """``iterations`` Gauss-Newton steps on |S(u, v) - x|^2 for each point x = X[m] (M, 3) from
    uv[m] (M, 2), updated in place and kept in [0, 1]^2 (``NurbsSurface.closest_points``); dist (M,)
    receives |(x - S) . n| at the last linearisation (the point-to-surface distance to first order).
    ``iterations`` >= 1."""
    Nu, dNu = np.empty(p + 1), np.empty(p + 1)
    Nv, dNv = np.empty(q + 1), np.empty(q + 1)
    lu_, ru_, wu_ = np.empty(p + 1), np.empty(p + 1), np.empty(max(p, 1))
    lv_, rv_, wv_ = np.empty(q + 1), np.empty(q + 1), np.empty(max(q, 1))
    d = np.empty((3, 3))
    acc = np.empty((3, 4))
    r0 = r1 = r2 = 0.0
    for m in range(X.shape[0]):
        for _ in range(iterations):
            _point_derivatives(ku, kv, p, q, Pw, uv[m, 0], uv[m, 1], Nu, dNu, Nv, dNv,
                               lu_, ru_, wu_, lv_, rv_, wv_, acc, d)
            r0, r1, r2 = X[m, 0] - d[0, 0], X[m, 1] - d[0, 1], X[m, 2] - d[0, 2]
            a = d[1, 0] * d[1, 0] + d[1, 1] * d[1, 1] + d[1, 2] * d[1, 2]
            b = d[1, 0] * d[2, 0] + d[1, 1] * d[2, 1] + d[1, 2] * d[2, 2]
            c = d[2, 0] * d[2, 0] + d[2, 1] * d[2, 1] + d[2, 2] * d[2, 2]
            gu = d[1, 0] * r0 + d[1, 1] * r1 + d[1, 2] * r2
            gv = d[2, 0] * r0 + d[2, 1] * r1 + d[2, 2] * r2
            det = a * c - b * b
            if abs(det) < 1e-300:
                det = 1e-300
            uv[m, 0] = min(max(uv[m, 0] + (c * gu - b * gv) / det, 0.0), 1.0)
            uv[m, 1] = min(max(uv[m, 1] + (a * gv - b * gu) / det, 0.0), 1.0)
        dist[m] = _normal_distance(d, r0, r1, r2)


@njit(**_INLINE)
def _normal_distance(d, r0, r1, r2):
    """|r . n| with n the unit normal S_u x S_v of d[1], d[2] (3,)."""
    n0 = d[1, 1] * d[2, 2] - d[1, 2] * d[2, 1]
    n1 = d[1, 2] * d[2, 0] - d[1, 0] * d[2, 2]
    n2 = d[1, 0] * d[2, 1] - d[1, 1] * d[2, 0]
    norm = max(np.sqrt(n0 * n0 + n1 * n1 + n2 * n2), 1e-300)
    return abs(r0 * n0 + r1 * n1 + r2 * n2) / norm


@njit(**_JIT)
def normal_distances(ku, kv, p, q, Pw, X, uv, dist):
    """dist[m] = |(X[m] - S) . n| at (u, v) = uv[m]: the distance of X[m] (M, 3) to the tangent plane
    of the surface at uv[m] (M, 2)."""
    Nu, dNu = np.empty(p + 1), np.empty(p + 1)
    Nv, dNv = np.empty(q + 1), np.empty(q + 1)
    lu_, ru_, wu_ = np.empty(p + 1), np.empty(p + 1), np.empty(max(p, 1))
    lv_, rv_, wv_ = np.empty(q + 1), np.empty(q + 1), np.empty(max(q, 1))
    d = np.empty((3, 3))
    acc = np.empty((3, 4))
    for m in range(X.shape[0]):
        _point_derivatives(ku, kv, p, q, Pw, uv[m, 0], uv[m, 1], Nu, dNu, Nv, dNv, lu_, ru_, wu_, lv_, rv_, wv_, acc, d)
        dist[m] = _normal_distance(d, X[m, 0] - d[0, 0], X[m, 1] - d[0, 1], X[m, 2] - d[0, 2])


@njit(**_JIT)
def banded_cholesky_solve(abT, B):
    """Solve A X = B for a symmetric positive definite banded A, given as abT (n, bw + 1) C-contiguous
    with abT[J, bw + I - J] = A[I, J] for J - bw <= I <= J (the transpose of LAPACK's upper banded
    form, so that a column lies together in memory), and B (n, r). Factors A = U^T U in place in abT (U
    upper, same storage) and returns (X (n, r), info): info 0, or j + 1 when the leading (j + 1)
    minor is not positive definite (X then undefined). One thread, no BLAS: the fit's systems
    are small (n <= a few thousand, bw ~ 3 nv) and the shared machines' BLAS threads only wait."""
    n, w = abT.shape
    bw = w - 1
    # the factorisation on the flat storage with unsigned indices: numba checks a signed index for
    # wrap-around on every access, which kept the inner product from running at speed (21 -> 13 ms
    # for the 100k-point fit's 1600 x 124 band, the same operations in the same order)
    flat = abT.reshape(-1)
    for j in range(n):
        k0 = max(0, j - bw)
        oj = uint64(j * w + bw - j)  # U[k, j] = flat[oj + k]
        for i in range(k0, j + 1):
            oi = uint64(i * w + bw - i)  # U[k, i] = flat[oi + k]
            at = uint64(j * w + bw + i - j)  # A[i, j], then U[i, j]
            s = flat[at]
            k, stop = uint64(max(k0, i - bw)), uint64(i)
            while k < stop:
                s -= flat[oi + k] * flat[oj + k]
                k += uint64(1)
            if i < j:
                flat[at] = s / flat[uint64(i * w + bw)]
            else:
                if not s > 0.0:
                    return np.empty_like(B), j + 1
                flat[at] = np.sqrt(s)
    r = B.shape[1]
    X = B.copy()
    for j in range(n):  # U^T y = b
        oj = bw - j
        for c in range(r):
            s = X[j, c]
            for k in range(max(0, j - bw), j):
                s -= abT[j, oj + k] * X[k, c]
            X[j, c] = s / abT[j, bw]
    for j in range(n - 1, -1, -1):  # U x = y, column by column
        oj = bw - j
        for c in range(r):
            X[j, c] /= abT[j, bw]
            xj = X[j, c]
            for k in range(max(0, j - bw), j):
                X[k, c] -= abT[j, oj + k] * xj
    return X, 0
