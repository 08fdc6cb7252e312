"""Least-squares NURBS fit of a scattered, unordered point cloud ("End-Effector Trajectory
Generation": the processed cloud is fitted by least squares to a NURBS surface, Eq.PointCloud.1).

Imports numpy, scipy and the perception package only (its compiled loops in ``_kernels``).

Method
------
1. Parameterisation: the points are projected onto the cloud's principal plane (PCA); the two
   in-plane coordinates, scaled to [0, 1], are (u, v). The plane normal is turned towards the
   ``viewpoint`` (the camera, the origin of C by default) and (u, v) ordered so that
   S_u x S_v points towards it.
2. Control net: given, or chosen from the data: about ``points_per_control_point`` points per
   unknown, split between u and v in the ratio of the cloud's extents, each side between
   degree + 1 and ``max_control_per_side``.
3. Least squares on the tensor-product B-spline basis (unit weights, so the rational surface is
   linear in P_ij): minimise |A P - X|^2 + lambda E(P) with E the discrete thin-plate energy
   of the control net (second differences uu, 2 uv, vv). lambda = ``smoothing`` x the mean
   diagonal of A^T A, so the regulariser is light where there is data and fills holes smoothly
   where there is none (against overfitting, as the paper asks). The normal equations are
   banded (control points in row-major order) and symmetric positive definite: summed knot cell
   by knot cell in a compiled loop, solved by a banded Cholesky factorisation.
4. Parameter correction: each point's (u, v) is moved to its foot point on the fitted surface
   (Gauss-Newton) and the net refitted, ``correction_iterations`` times.
   Points farther than ``trim_sigma`` robust sigmas from the surface are trimmed from the
   refit (flying pixels).
5. Residuals: distances from the points used to the final surface (to their tangent plane at
   the corrected foot point).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from aersom_twin.perception._bspline import clamped_uniform_knots
from aersom_twin.perception._errors import CloudError
from aersom_twin.perception._kernels import band_width, banded_cholesky_solve, gram_banded, normal_distances
from aersom_twin.perception._nurbs import NurbsSurface, SurfaceFrame

ProgressCallback = Callable[[float, str], None]


@dataclass(frozen=True, kw_only=True)
class FitConfig:
    """Parameters of ``fit_surface``. ``control_net`` None chooses it from the data."""

    degree_u: int = 3
    degree_v: int = 3
    control_net: tuple[int, int] | None = None
    points_per_control_point: float = 40.0
    max_control_per_side: int = 40
    smoothing: float = 1e-4
    correction_iterations: int = 1
    # Robust trimming (assumed: 4 sigma keeps 99.99 % of Gaussian noise): at each parameter
    # correction, points farther from the surface than trim_sigma x (1.4826 x median distance)
    # are left out of the next solve; 0 disables. Catches flying pixels the filter missed.
    trim_sigma: float = 4.0
    foot_point_iterations: int = 1
    coverage_resolution: int = 48
    max_points: int = 2_000_000


@dataclass(frozen=True, kw_only=True)
class FitReport:
    """What the fit did. Residuals are point-to-surface distances of the points used."""

    points_in: int
    points_used: int
    fit_time_s: float
    rms_residual_mm: float
    max_residual_mm: float
    control_net: tuple[int, int]
    degree: tuple[int, int]

    def to_json(self) -> dict:
        return {
            "points_in": self.points_in,
            "points_used": self.points_used,
            "fit_time_s": self.fit_time_s,
            "rms_residual_mm": self.rms_residual_mm,
            "max_residual_mm": self.max_residual_mm,
            "control_net": list(self.control_net),
            "degree": list(self.degree),
        }


@dataclass(frozen=True, kw_only=True)
class FitResult:
    surface: NurbsSurface
    report: FitReport
    uv: np.ndarray  # (N, 2) foot-point parameters of all N input points
    residual_m: np.ndarray  # (N,) point-to-surface distances of all input points
    used: np.ndarray  # (N,) bool: the point took part in the final solve (not trimmed)


def validate_points(points: np.ndarray, *, min_points: int = 1, what: str = "point cloud") -> np.ndarray:
    """(N, 3) finite float array or ``CloudError`` naming what is wrong."""
    try:
        X = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CloudError(f"{what} is not numeric ({exc})") from exc
    if X.ndim != 2 or X.shape[1] != 3:
        raise CloudError(f"{what} must be an N x 3 array of x, y, z; got shape {X.shape}")
    if X.shape[0] == 0:
        raise CloudError(f"{what} is empty (0 points)")
    bad = ~np.all(np.isfinite(X), axis=1)
    if np.any(bad):
        raise CloudError(f"{what} has {int(bad.sum())} points with NaN or infinite coordinates")
    if X.shape[0] < min_points:
        raise CloudError(f"{what} has {X.shape[0]} points, fewer than the {min_points} needed")
    return X


def _choose_net(n_points: int, extent: tuple[float, float], cfg: FitConfig) -> tuple[int, int]:
    lo_u, lo_v = cfg.degree_u + 1, cfg.degree_v + 1
    total = max(lo_u * lo_v, n_points / cfg.points_per_control_point)
    aspect = max(extent[0], 1e-12) / max(extent[1], 1e-12)
    nu = math.sqrt(total * aspect)
    nv = total / max(nu, 1.0)
    cap = cfg.max_control_per_side
    return int(np.clip(round(nu), lo_u, cap)), int(np.clip(round(nv), lo_v, cap))


def _second_difference_gram(n: int) -> np.ndarray:
    """D^T D (n, n) of the second difference operator D ((n - 2, n), rows [1, -2, 1]); zero for n <= 2."""
    G = np.zeros((n, n))
    for r in range(n - 2):
        d = np.array([1.0, -2.0, 1.0])
        G[r:r + 3, r:r + 3] += np.outer(d, d)
    return G


def _first_difference_gram(n: int) -> np.ndarray:
    """D^T D (n, n) of the first difference operator D ((n - 1, n), rows [-1, 1])."""
    return np.diag(np.r_[1.0, 2.0 * np.ones(n - 2), 1.0]) - np.eye(n, k=1) - np.eye(n, k=-1)


def _thin_plate_banded(nu: int, nv: int, bw: int) -> np.ndarray:
    """The thin-plate energy's matrix R (P^T R P = sum of squared second differences uu, 2 uv, vv of
    the row-major net) in ``_kernels.banded_cholesky_solve``'s storage abT (nu nv, bw + 1).
    R = G2u (x) I + I (x) G2v + 2 G1u (x) G1v (Kronecker products of the 1-D difference Grams):
    it couples (i, j) to (i + di, j + dj) for di <= 2, |dj| <= 2 only, so it is written offset by
    offset without forming the (nu nv)^2 matrix."""
    G2u, G2v = _second_difference_gram(nu), _second_difference_gram(nv)
    G1u, G1v = _first_difference_gram(nu), _first_difference_gram(nv)
    abT = np.zeros((nu * nv, bw + 1))
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    i, j = i.ravel(), j.ravel()
    for di in range(3):
        for dj in range(-2, 3):
            if di == 0 and dj < 0:  # the lower triangle: the same entries seen from the other side
                continue
            i2, j2 = i + di, j + dj
            ok = (i2 < nu) & (j2 >= 0) & (j2 < nv)
            a, b, a2, b2 = i[ok], j[ok], i2[ok], j2[ok]
            value = G2u[a, a2] * (dj == 0) + (di == 0) * G2v[b, b2] + 2.0 * G1u[a, a2] * G1v[b, b2]
            if not np.any(value):
                continue
            off = di * nv + dj
            if off > bw:
                raise ValueError("matrix wider than its band")
            abT[a2 * nv + b2, bw - off] = value
    return abT


def _normal_equations(ku, kv, p: int, q: int, nu: int, nv: int, uv: np.ndarray, X: np.ndarray,
                      keep: np.ndarray | None = None):
    """A^T A in upper banded form ((nu nv, bw + 1), ``_kernels.band_width``) and A^T X ((nu nv, 3))
    of the tensor-product basis matrix A over the points with ``keep`` (all without), without
    forming A: a compiled loop adds each point's (p+1)(q+1) basis products (``_kernels.gram_banded``)."""
    if keep is None:
        keep = np.ones(uv.shape[0], dtype=bool)
    return gram_banded(ku, kv, p, q, nu, nv, band_width(p, q, nu, nv), uv, X, keep)


def _coverage(uv: np.ndarray, res_u: int, res_v: int) -> np.ndarray:
    grid = np.zeros((res_u, res_v), dtype=bool)
    i = np.clip((uv[:, 0] * res_u).astype(int), 0, res_u - 1)
    j = np.clip((uv[:, 1] * res_v).astype(int), 0, res_v - 1)
    grid[i, j] = True
    closed = ndimage.binary_closing(np.pad(grid, 2), structure=np.ones((3, 3)), iterations=1)[2:-2, 2:-2]
    return ndimage.binary_fill_holes(closed | grid)


def fit_surface(
    points: np.ndarray,
    config: FitConfig = FitConfig(),
    *,
    viewpoint: np.ndarray | None = None,
    frame: SurfaceFrame = SurfaceFrame(),
    progress: ProgressCallback | None = None,
) -> FitResult:
    """Fit a NURBS surface to scattered points (N, 3) in ``frame`` (camera frame C by default).

    ``viewpoint`` (3,) in the same frame: the surface normal is oriented towards it (default the
    frame origin, i.e. the camera). ``progress(fraction, message)`` is called between stages.
    Raises ``CloudError`` for clouds that cannot define a surface."""
    t0 = time.perf_counter()
    say = progress or (lambda f, m: None)
    cfg = config
    if cfg.degree_u < 1 or cfg.degree_v < 1:
        raise CloudError(f"fit degrees must be >= 1, got ({cfg.degree_u}, {cfg.degree_v})")
    if not (cfg.smoothing >= 0.0 and math.isfinite(cfg.smoothing)):
        raise CloudError(f"smoothing must be a finite number >= 0, got {cfg.smoothing}")
    if cfg.points_per_control_point <= 0 or cfg.max_control_per_side < max(cfg.degree_u, cfg.degree_v) + 1:
        raise CloudError("points_per_control_point must be > 0 and max_control_per_side at least degree + 1")
    X = validate_points(points)
    n_in = X.shape[0]
    if n_in > cfg.max_points:
        raise CloudError(f"point cloud has {n_in} points; the fit accepts at most {cfg.max_points} "
                         "(down-sample it first)")
    if cfg.control_net is not None:
        nu, nv = (int(x) for x in cfg.control_net)
        if nu < cfg.degree_u + 1 or nv < cfg.degree_v + 1:
            raise CloudError(
                f"control net {nu} x {nv} is too small for degree ({cfg.degree_u}, {cfg.degree_v}); "
                f"each side needs at least degree + 1"
            )
        needed = nu * nv
    else:
        needed = (cfg.degree_u + 1) * (cfg.degree_v + 1)
    if n_in < needed:
        raise CloudError(f"point cloud has {n_in} points, fewer than the {needed} control points of the net")

    # 1. principal plane
    say(0.02, "principal plane")
    c = X.mean(axis=0)
    Y = X - c
    cov = (Y.T @ Y) / n_in
    evals, evecs = np.linalg.eigh(cov)  # ascending
    sig = np.sqrt(np.maximum(evals, 0.0))
    if sig[2] <= 1e-9:
        raise CloudError("all points coincide: a surface needs points spread over an area")
    if sig[1] <= 1e-6 * sig[2]:
        raise CloudError("all points lie on a line: a surface needs points spread over an area")
    e1, e2, e3 = evecs[:, 2], evecs[:, 1], evecs[:, 0]
    vp = np.zeros(3) if viewpoint is None else np.asarray(viewpoint, dtype=float)
    if np.dot(e3, vp - c) < 0.0:
        e3 = -e3
    if np.dot(np.cross(e1, e2), e3) < 0.0:
        e2 = -e2
    s, t = Y @ e1, Y @ e2
    s0, s1, t0_, t1 = s.min(), s.max(), t.min(), t.max()
    uv = np.stack([(s - s0) / (s1 - s0), (t - t0_) / (t1 - t0_)], axis=1)

    if cfg.control_net is None:
        nu, nv = _choose_net(n_in, (s1 - s0, t1 - t0_), cfg)
    p, q = cfg.degree_u, cfg.degree_v
    ku, kv = clamped_uniform_knots(nu, p), clamped_uniform_knots(nv, q)
    ones = np.ones((nu, nv))

    bw = band_width(p, q, nu, nv)
    R_band = _thin_plate_banded(nu, nv, bw)

    def solve(uv_: np.ndarray, keep: np.ndarray | None = None) -> NurbsSurface:
        AtA, AtX = _normal_equations(ku, kv, p, q, nu, nv, uv_, X, keep)
        lam = cfg.smoothing * float(AtA[:, bw].mean())  # the mean diagonal of A^T A
        # symmetric positive definite unless the data and the regulariser leave a direction free
        AtA += lam * R_band
        P, info = banded_cholesky_solve(AtA, AtX)
        if info:  # singular: data cannot define the net
            raise CloudError(f"the cloud cannot determine a {nu} x {nv} control net "
                             f"(control point {info - 1} is not pinned by the data or the smoothing)")
        if not np.all(np.isfinite(P)):
            raise CloudError(f"the cloud cannot determine a {nu} x {nv} control net")
        return NurbsSurface(degree_u=p, degree_v=q, knots_u=ku, knots_v=kv,
                            control_points=P.reshape(nu, nv, 3), weights=ones, frame=frame)

    stages = cfg.correction_iterations + 1
    say(0.05, f"least squares {nu} x {nv} net on {n_in} points")
    surf = solve(uv)
    keep = np.ones(n_in, dtype=bool)
    for k in range(cfg.correction_iterations):
        say(0.05 + 0.8 * (k + 1) / stages, f"parameter correction {k + 1}/{cfg.correction_iterations}")
        uv, dist = surf.closest_points(
            X, uv0=uv, iterations=max(cfg.foot_point_iterations, 1), return_points=False, return_normal_distance=True
        )
        if cfg.trim_sigma > 0.0:
            sigma = 1.4826 * float(np.median(dist))
            keep = dist <= cfg.trim_sigma * max(sigma, 1e-12)
            if keep.sum() < nu * nv:
                keep = np.ones(n_in, dtype=bool)
        surf = solve(uv, None if keep.all() else keep)
    say(0.9, "residuals")
    # distance to the tangent plane at the current foot-point estimate: the point-to-surface
    # distance to first order (exact on a plane; the foot points are already corrected)
    res = np.empty(n_in)
    normal_distances(ku, kv, p, q, surf.homogeneous, X, uv, res)
    used = res[keep]
    cov_grid = _coverage(uv[keep], cfg.coverage_resolution, cfg.coverage_resolution)
    surf = NurbsSurface(degree_u=p, degree_v=q, knots_u=ku, knots_v=kv, control_points=surf.control_points,
                        weights=ones, frame=frame, coverage=cov_grid)
    report = FitReport(
        points_in=n_in,
        points_used=int(keep.sum()),
        fit_time_s=time.perf_counter() - t0,
        rms_residual_mm=float(np.sqrt(np.mean(used**2)) * 1e3),
        max_residual_mm=float(used.max() * 1e3),
        control_net=(nu, nv),
        degree=(p, q),
    )
    say(1.0, "done")
    return FitResult(surface=surf, report=report, uv=uv, residual_m=res, used=keep)
