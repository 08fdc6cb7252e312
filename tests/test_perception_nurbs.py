"""NURBS surface (Eq.PointCloud.1-2) and its least-squares fit."""

import json

import numpy as np
import pytest

from aersom_twin.perception import CloudError, FitConfig, NurbsSurface, SurfaceError, bspline_surface, fit_surface


def known_surface(seed: int = 1) -> NurbsSurface:
    """A bumpy rational surface, 0.4 x 0.3 m, degrees (3, 2), weights 0.7..1.4, normal ~ +z."""
    rng = np.random.default_rng(seed)
    nu, nv = 6, 5
    g = np.stack(np.meshgrid(np.linspace(0, 0.4, nu), np.linspace(0, 0.3, nv), indexing="ij"), -1)
    P = np.concatenate([g + rng.normal(0, 0.01, (nu, nv, 2)), rng.normal(0, 0.03, (nu, nv, 1))], -1)
    return bspline_surface(P, 3, 2, rng.uniform(0.7, 1.4, (nu, nv)))


def test_partition_of_unity_and_corner_interpolation():
    s = known_surface()
    from aersom_twin.perception._nurbs import basis_functions, find_span

    u = np.random.default_rng(0).uniform(0, 1, 500)
    span = find_span(s.knots_u, 3, 6, u)
    N, dN = basis_functions(s.knots_u, 3, span, u, derivative=True)
    assert np.allclose(N.sum(axis=1), 1.0)
    assert np.allclose(dN.sum(axis=1), 0.0, atol=1e-9)
    P = s.control_points
    assert np.allclose(s.evaluate([0, 1, 0, 1], [0, 0, 1, 1]), [P[0, 0], P[-1, 0], P[0, -1], P[-1, -1]])


def test_rational_evaluation_matches_definition():
    """Direct double sum of Eq.PointCloud.1 with Cox-de Boor recursion."""
    s = known_surface()

    def N(i, p, u, U):
        if p == 0:
            return 1.0 if (U[i] <= u < U[i + 1]) else 0.0
        a = 0.0 if U[i + p] == U[i] else (u - U[i]) / (U[i + p] - U[i]) * N(i, p - 1, u, U)
        b = 0.0 if U[i + p + 1] == U[i + 1] else (U[i + p + 1] - u) / (U[i + p + 1] - U[i + 1]) * N(i + 1, p - 1, u, U)
        return a + b

    for u, v in [(0.13, 0.77), (0.5, 0.5), (0.91, 0.05)]:
        num, den = np.zeros(3), 0.0
        for i in range(6):
            for j in range(5):
                b = N(i, 3, u, s.knots_u) * N(j, 2, v, s.knots_v) * s.weights[i, j]
                num += b * s.control_points[i, j]
                den += b
        assert np.allclose(s.evaluate([u], [v])[0], num / den, atol=1e-12)


def test_analytic_derivatives_match_finite_differences():
    s = known_surface()
    rng = np.random.default_rng(2)
    u, v = rng.uniform(0.01, 0.99, 300), rng.uniform(0.01, 0.99, 300)
    S, Su, Sv = s.derivatives(u, v)
    h = 1e-6
    assert np.allclose((s.evaluate(u + h, v) - s.evaluate(u - h, v)) / (2 * h), Su, atol=1e-7)
    assert np.allclose((s.evaluate(u, v + h) - s.evaluate(u, v - h)) / (2 * h), Sv, atol=1e-7)
    n = s.normals(u, v)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(np.einsum("ij,ij->i", n, Su), 0.0, atol=1e-9)
    assert np.all(n[:, 2] > 0.0)  # this net's normal faces +z


def test_tessellation_faces_follow_normal():
    s = known_surface()
    V, F, uv = s.tessellate(20, 15)
    assert V.shape == (300, 3) and F.shape == (2 * 19 * 14, 3)
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    c = uv[F].mean(axis=1)
    n = s.normals(c[:, 0], c[:, 1])
    assert np.all(np.einsum("ij,ij->i", fn, n) > 0.0)


def test_json_round_trip(tmp_path):
    s = known_surface()
    s2 = NurbsSurface.load(s.save(tmp_path / "s.json"))
    assert np.array_equal(s2.control_points, s.control_points)
    assert np.array_equal(s2.weights, s.weights)
    obj = json.loads((tmp_path / "s.json").read_text())
    for key in ("degree_u", "degree_v", "knots_u", "knots_v", "control_points", "weights", "frame"):
        assert key in obj
    assert np.array(obj["control_points"]).shape == (6, 5, 3)
    bad = dict(obj, weights=[[1.0] * 5] * 5)
    with pytest.raises(SurfaceError, match="weights"):
        NurbsSurface.from_json(bad)
    (tmp_path / "x.json").write_text("not json")
    with pytest.raises(SurfaceError, match="not a JSON"):
        NurbsSurface.load(tmp_path / "x.json")


def test_fit_recovers_known_surface():
    """Done-when: 50k scattered points with 0.5 mm noise -> RMS to the true surface < 0.25 mm and
    mean normal error < 2 deg; the fitted normal faces the viewpoint."""
    true = known_surface()
    rng = np.random.default_rng(3)
    n = 50_000
    u, v = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    X0 = true.evaluate(u, v)
    X = X0 + rng.normal(0.0, 0.0005, X0.shape)
    fit = fit_surface(X, viewpoint=np.array([0.2, 0.15, 1.0]))
    f = fit.surface
    uvf, foot = f.closest_points(X0, uv0=fit.uv, iterations=4)
    rms_mm = np.sqrt(np.mean(np.sum((X0 - foot) ** 2, axis=1))) * 1e3
    cos = np.einsum("ij,ij->i", f.normals(uvf[:, 0], uvf[:, 1]), true.normals(u, v))
    ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert rms_mm < 0.25, rms_mm
    assert ang.mean() < 2.0, ang.mean()
    # residuals of the noisy points are the noise's normal component (sigma 0.5 mm)
    assert 0.4 < fit.report.rms_residual_mm < 0.6


def test_fit_100k_points():
    """100k points with 0.5 mm noise: RMS to the true surface at most 0.1 mm (the noise averages
    out over ~60 points per control point); the speed budget is ``aersom-twin bench``'s
    nurbs_fit_s."""
    true = known_surface()
    rng = np.random.default_rng(4)
    X0 = true.evaluate(rng.uniform(0, 1, 100_000), rng.uniform(0, 1, 100_000))
    fit = fit_surface(X0 + rng.normal(0, 5e-4, (100_000, 3)))
    assert fit.report.points_used >= 99_990  # 4-sigma trimming drops a handful of Gaussian tails
    _, foot = fit.surface.closest_points(X0, uv0=fit.uv, iterations=4)
    rms_mm = np.sqrt(np.mean(np.sum((X0 - foot) ** 2, axis=1))) * 1e3
    assert rms_mm <= 0.1, rms_mm


def test_compiled_evaluation_matches_sparse_basis():
    """Many points go through the compiled loops (_kernels); the sparse basis matrices and the
    few-point gather (<= 64 points) are the same sums written another way."""
    s = known_surface()
    rng = np.random.default_rng(8)
    u, v = rng.uniform(0, 1, 500), rng.uniform(0, 1, 500)
    A, A_u, A_v = s.basis_matrices(u, v, derivative=True)
    Pw = s.homogeneous.reshape(-1, 4)
    Aw, Au, Av = A @ Pw, A_u @ Pw, A_v @ Pw
    S_ref = Aw[:, :3] / Aw[:, 3:]
    Su_ref = (Au[:, :3] - Au[:, 3:] * S_ref) / Aw[:, 3:]
    Sv_ref = (Av[:, :3] - Av[:, 3:] * S_ref) / Aw[:, 3:]
    S, Su, Sv = s.derivatives(u, v)
    np.testing.assert_allclose(S, S_ref, atol=1e-14)
    np.testing.assert_allclose(Su, Su_ref, atol=1e-12)
    np.testing.assert_allclose(Sv, Sv_ref, atol=1e-12)
    # foot points: the compiled Gauss-Newton loop against the vectorised one on chunks of 50
    X = S + rng.normal(0, 0.003, S.shape)
    uv0 = np.stack([u, v], 1) + rng.normal(0, 0.02, (500, 2))
    uv, foot, dist = s.closest_points(X, uv0=uv0, iterations=3, return_normal_distance=True)
    parts = [s.closest_points(X[i:i + 50], uv0=uv0[i:i + 50], iterations=3, return_normal_distance=True)
             for i in range(0, 500, 50)]
    np.testing.assert_allclose(uv, np.concatenate([p[0] for p in parts]), atol=1e-12)
    np.testing.assert_allclose(foot, np.concatenate([p[1] for p in parts]), atol=1e-12)
    np.testing.assert_allclose(dist, np.concatenate([p[2] for p in parts]), atol=1e-12)


def _unband(abT: np.ndarray, bw: int) -> np.ndarray:
    """The symmetric matrix of ``banded_cholesky_solve``'s storage abT[J, bw + I - J] = A[I, J]."""
    n = abT.shape[0]
    full = np.zeros((n, n))
    for J in range(n):
        for I in range(max(0, J - bw), J + 1):
            full[I, J] = full[J, I] = abT[J, bw + I - J]
    return full


def _thin_plate_dense(nu: int, nv: int) -> np.ndarray:
    """R with P^T R P = sum of the squared second differences uu, 2 uv, vv of the row-major net,
    from the difference operators themselves."""
    def diff(n, order):
        return np.diff(np.eye(n), n=order, axis=0)

    Duu = np.kron(diff(nu, 2), np.eye(nv))
    Dvv = np.kron(np.eye(nu), diff(nv, 2))
    Duv = np.kron(diff(nu, 1), diff(nv, 1))
    return Duu.T @ Duu + Dvv.T @ Dvv + 2.0 * Duv.T @ Duv


@pytest.mark.parametrize("nu, nv, p, q", [(7, 6, 3, 2), (2, 5, 1, 3), (4, 2, 3, 1), (3, 3, 2, 2)])
def test_thin_plate_energy_in_band_form(nu, nv, p, q):
    """The banded thin-plate matrix is the energy of the net's second differences: P^T R P equals
    the sum of squared uu, 2 uv and vv differences of a random net, and R has the band's shape."""
    from aersom_twin.perception._fit import _thin_plate_banded
    from aersom_twin.perception._kernels import band_width

    bw = band_width(p, q, nu, nv)
    R = _unband(_thin_plate_banded(nu, nv, bw), bw)
    np.testing.assert_array_equal(R, _thin_plate_dense(nu, nv))
    P = np.random.default_rng(3).normal(size=(nu, nv))
    energy = (np.diff(P, 2, axis=0) ** 2).sum() + (np.diff(P, 2, axis=1) ** 2).sum() \
        + 2.0 * (np.diff(np.diff(P, 1, axis=0), 1, axis=1) ** 2).sum()
    assert P.ravel() @ R @ P.ravel() == pytest.approx(energy, rel=1e-12)


def test_banded_normal_equations_match_dense_least_squares():
    """The fit's compiled normal equations and banded Cholesky solve give the dense least-squares
    solution of |A P - X|^2 + lambda P^T R P; an unpinned control point is reported, not solved."""
    from aersom_twin.perception._fit import _normal_equations, _thin_plate_banded
    from aersom_twin.perception._kernels import band_width, banded_cholesky_solve

    nu, nv, p, q = 7, 6, 3, 2
    s = bspline_surface(np.zeros((nu, nv, 3)), p, q)
    rng = np.random.default_rng(9)
    uv = rng.uniform(0, 1, (400, 2))
    X = rng.normal(size=(400, 3))
    keep = rng.uniform(size=400) > 0.1
    A = s.basis_matrices(uv[keep, 0], uv[keep, 1])[0].toarray()
    R = _thin_plate_dense(nu, nv)
    bw = band_width(p, q, nu, nv)
    AtA, AtX = _normal_equations(s.knots_u, s.knots_v, p, q, nu, nv, uv, X, keep)
    np.testing.assert_allclose(_unband(AtA, bw), A.T @ A, atol=1e-12)
    np.testing.assert_allclose(AtX, A.T @ X[keep], atol=1e-12)
    lam = 1e-3
    P, info = banded_cholesky_solve(AtA + lam * _thin_plate_banded(nu, nv, bw), AtX)
    assert info == 0
    np.testing.assert_allclose(P, np.linalg.solve(A.T @ A + lam * R, A.T @ X[keep]), atol=1e-9)
    # without data near u = 0 and without smoothing, the first control points are free
    AtA0, AtX0 = _normal_equations(s.knots_u, s.knots_v, p, q, nu, nv, uv, X, uv[:, 0] > 0.5)
    assert banded_cholesky_solve(AtA0, AtX0)[1] > 0


def test_given_control_net_and_progress():
    true = known_surface()
    rng = np.random.default_rng(5)
    X = true.evaluate(rng.uniform(0, 1, 3000), rng.uniform(0, 1, 3000))
    seen = []
    fit = fit_surface(X, FitConfig(control_net=(20, 16)), progress=lambda f, m: seen.append(f))
    assert fit.surface.control_net == (20, 16)
    assert seen[-1] == 1.0 and seen == sorted(seen)
    assert fit.report.rms_residual_mm < 0.2, fit.report


@pytest.mark.parametrize(
    "points, match",
    [
        (np.zeros((0, 3)), "empty"),
        (np.array([[0, 0, 0], [1, np.nan, 0]] * 50), "NaN or infinite"),
        (np.array([[0, 0, 0], [1, np.inf, 0]] * 50), "NaN or infinite"),
        (np.random.default_rng(0).normal(size=(10, 3)), "fewer than"),
        (np.outer(np.linspace(0, 1, 500), [1.0, 2.0, 3.0]), "line"),
        (np.ones((500, 3)), "coincide"),
        (np.ones((500, 2)), "N x 3"),
    ],
)
def test_bad_clouds_raise_clear_errors(points, match):
    with pytest.raises(CloudError, match=match):
        fit_surface(points)


def test_control_net_larger_than_cloud():
    X = np.random.default_rng(0).uniform(size=(100, 3)) * [1, 1, 0.01]
    with pytest.raises(CloudError, match="fewer than the 400 control points"):
        fit_surface(X, FitConfig(control_net=(20, 20)))


def test_the_compiled_knot_span_is_find_spans_for_any_knots():
    """The loops' span (guessed as for uniform knots, then walked) is ``find_span``'s for uniform,
    non-uniform and repeated inner knots, at the knots themselves, the ends, outside [0, 1] and NaN."""
    from numba import njit

    from aersom_twin.perception._bspline import clamped_uniform_knots, find_span
    from aersom_twin.perception._kernels import _span

    @njit
    def spans(knots, p, n, u):
        out = np.empty(u.shape[0], np.int64)
        for m in range(u.shape[0]):
            out[m] = _span(knots, p, n, u[m])
        return out

    rng = np.random.default_rng(4)
    cases = [(clamped_uniform_knots(n, p), p, n) for n, p in ((4, 3), (9, 3), (40, 3), (5, 1), (7, 2))]
    for n, p in ((12, 3), (8, 2), (6, 1)):
        inner = np.sort(rng.uniform(0.0, 1.0, n - p - 1) ** 3)  # crowded near 0
        inner[len(inner) // 2] = inner[len(inner) // 2 - 1]  # a repeated knot
        cases.append((np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)]), p, n))
    for knots, p, n in cases:
        u = np.concatenate([rng.uniform(0.0, 1.0, 500), knots, [0.0, 1.0, -0.5, 1.5, np.nextafter(1.0, 0.0)],
                            [np.nan, np.inf, -np.inf]])
        np.testing.assert_array_equal(spans(knots, p, n, u), find_span(knots, p, n, u), err_msg=f"{knots}")
