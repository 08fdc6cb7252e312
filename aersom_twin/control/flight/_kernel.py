"""The flight controller's 200 Hz arithmetic, compiled (numba, nopython): the momentum observer
(Eq.FlightControl.1-2), the coupling wrench W_m (Eq.FlightControl.0) and the control law up to the
commanded wrench (Eq.FlightControl.3-5). The same operations in the same order as the plain-float
Python they replaced, so the results are the same to the last bit; ``FlightController`` keeps the
two small matrix products (numpy's BLAS) and the bounded allocation in Python.

State and constants live in float64 arrays laid out by the index names below, owned by
``WrenchEstimator`` (``E_*``) and ``FlightController`` (``S_*``, ``P_*``); the coupling constants of
a ``ManipulatorParams`` are ``M_*``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, error_model="numpy")

# ---- the observer's state (E_*) and constants (EP_*)
E_STARTED, E_HAS_PRESET = 0, 1
E_PRESET_F, E_PRESET_T = 2, 5  # pending preset: force (3) in I, torque (3) in B
E_LIN0, E_ANG0, E_INT_LIN, E_INT_ANG = 8, 11, 14, 17
E_F_I, E_TAU_B, E_R = 20, 23, 26  # estimate: force in I, torque in B; last R_IB row-major (9)
E_SIZE = 35
EP_MASS, EP_WEIGHT_Z, EP_KE, EP_J = 0, 1, 2, 8  # m_s, m_s g, K_e (6), J_b (3)
EP_SIZE = 11

# ---- the manipulator's constants for W_m (M_*)
M_MASS, M_COM, M_P_BM, M_J = 0, 1, 4, 7  # m_m, com in M (3), p_BM (3), diag J_M (3)
M_SIZE = 10

# ---- the controller's state (S_*) and constants (P_*)
S_T_PREV, S_HAS_T, S_ETA_RATE_PREV, S_HAS_ETA_RATE, S_ETA_ACCEL, S_HAS_LAST, S_HAS_FILTER = range(7)
S_V_F, S_W_F, S_W_M_PREV, S_W_ALLOC_PREV, S_ACT_BIAS = 7, 10, 13, 19, 25
S_SIZE = 31
(P_DT, P_TAU_ETA, P_TAU_TWIST, P_TAU_BIAS, P_MASS, P_G, P_TELEMETRY, P_ESTIMATOR, P_COUPLING,
 P_DYNAMIC, P_WSQ_MIN, P_WSQ_MAX) = range(12)
P_KP, P_KV, P_J = 12, 18, 24
P_SIZE = 27

# ---- the update's outputs (O_*): errors, commanded wrench, W_m, W_e_hat (all in B), rotor speeds
O_E_POS, O_E_ATT, O_E_VEL, O_E_W, O_W_CMD, O_W_M, O_W_E_HAT, O_OMEGA = 0, 3, 6, 9, 12, 18, 24, 30
O_SIZE = 36

# packed for one call (each array argument costs the dispatcher ~0.2 us): the controller's constants
# then the observer's, the manipulator's, A and A^-1 (6 x 6 row-major) in one array; the controller's
# state then the observer's (WrenchEstimator.state is a view of it); the reference (R_d row-major, p_d,
# v_d, omega_d, a_d, domega_d)
PK_EST, PK_MC = P_SIZE, P_SIZE + EP_SIZE
PK_A = PK_MC + M_SIZE
PK_A_INV = PK_A + 36
PK_SIZE = PK_A_INV + 36
SK_EST = S_SIZE
SK_WORK = S_SIZE + E_SIZE  # work rows of one update (no allocation per update)
SK_SIZE = SK_WORK + 27
R_R_D, R_P_D, R_V_D, R_OMEGA_D, R_A_D, R_DOMEGA_D = 0, 9, 12, 15, 18, 21
R_SIZE = 24

# flight_update's return codes: rotor speeds in O_OMEGA; A^-1 W_cmd outside the rotor box (the
# caller solves the bounded allocation); a non-finite input or output
OK, SATURATED, BAD_POSE, BAD_JOINT, BAD_WRENCH = 0, 1, 2, 3, 4


@njit(**_JIT)
def estimator_update(st, prm, dt_s, v, r, w, Wc, Wm, P, use_P, out):
    """One observer update (``WrenchEstimator.update``): ``v`` (3,) in I, ``r`` (9,) R_IB row-major,
    ``w`` (3,) in B, ``Wc``/``Wm`` (6,) in B, ``P`` (3,) in I read when ``use_P``; the estimate (6,)
    in B into ``out``."""
    m = prm[EP_MASS]
    if use_P:
        lin0, lin1, lin2 = m * v[0] + P[0], m * v[1] + P[1], m * v[2] + P[2]
    else:
        lin0, lin1, lin2 = m * v[0], m * v[1], m * v[2]
    J0, J1, J2 = prm[EP_J], prm[EP_J + 1], prm[EP_J + 2]
    w0, w1, w2 = w[0], w[1], w[2]
    Jw0, Jw1, Jw2 = J0 * w0, J1 * w1, J2 * w2
    for i in range(9):
        st[E_R + i] = r[i]
    if st[E_STARTED] == 0.0:
        st[E_LIN0], st[E_LIN0 + 1], st[E_LIN0 + 2] = lin0, lin1, lin2
        st[E_ANG0], st[E_ANG0 + 1], st[E_ANG0 + 2] = Jw0, Jw1, Jw2
        st[E_STARTED] = 1.0
        if st[E_HAS_PRESET] != 0.0:
            st[E_HAS_PRESET] = 0.0
            for i in range(3):
                st[E_F_I + i] = st[E_PRESET_F + i]
                st[E_TAU_B + i] = st[E_PRESET_T + i]
                st[E_INT_LIN + i] = -st[E_PRESET_F + i] / prm[EP_KE + i]
                st[E_INT_ANG + i] = -st[E_PRESET_T + i] / prm[EP_KE + 3 + i]
        estimate_B(st, out)
        return
    # model part of the momentum rate (everything except W_e), with the previous estimate
    if use_P:
        f0, f1, f2 = Wc[0], Wc[1], Wc[2]
    else:
        f0, f1, f2 = Wc[0] + Wm[0], Wc[1] + Wm[1], Wc[2] + Wm[2]
    rl0 = r[0] * f0 + r[1] * f1 + r[2] * f2
    rl1 = r[3] * f0 + r[4] * f1 + r[5] * f2
    rl2 = r[6] * f0 + r[7] * f1 + r[8] * f2 - prm[EP_WEIGHT_Z]
    ra0 = Wc[3] + Wm[3] - (w1 * Jw2 - w2 * Jw1)
    ra1 = Wc[4] + Wm[4] - (w2 * Jw0 - w0 * Jw2)
    ra2 = Wc[5] + Wm[5] - (w0 * Jw1 - w1 * Jw0)
    st[E_INT_LIN] = st[E_INT_LIN] + dt_s * (rl0 + st[E_F_I])
    st[E_INT_LIN + 1] = st[E_INT_LIN + 1] + dt_s * (rl1 + st[E_F_I + 1])
    st[E_INT_LIN + 2] = st[E_INT_LIN + 2] + dt_s * (rl2 + st[E_F_I + 2])
    st[E_INT_ANG] = st[E_INT_ANG] + dt_s * (ra0 + st[E_TAU_B])
    st[E_INT_ANG + 1] = st[E_INT_ANG + 1] + dt_s * (ra1 + st[E_TAU_B + 1])
    st[E_INT_ANG + 2] = st[E_INT_ANG + 2] + dt_s * (ra2 + st[E_TAU_B + 2])
    st[E_F_I] = prm[EP_KE] * (lin0 - st[E_LIN0] - st[E_INT_LIN])
    st[E_F_I + 1] = prm[EP_KE + 1] * (lin1 - st[E_LIN0 + 1] - st[E_INT_LIN + 1])
    st[E_F_I + 2] = prm[EP_KE + 2] * (lin2 - st[E_LIN0 + 2] - st[E_INT_LIN + 2])
    st[E_TAU_B] = prm[EP_KE + 3] * (Jw0 - st[E_ANG0] - st[E_INT_ANG])
    st[E_TAU_B + 1] = prm[EP_KE + 4] * (Jw1 - st[E_ANG0 + 1] - st[E_INT_ANG + 1])
    st[E_TAU_B + 2] = prm[EP_KE + 5] * (Jw2 - st[E_ANG0 + 2] - st[E_INT_ANG + 2])
    estimate_B(st, out)


@njit(**_JIT)
def estimate_B(st, out):
    """The estimate (6,) [F; tau] in B into ``out`` (the force rotated with the last R_IB; zero
    before the first update)."""
    if st[E_STARTED] == 0.0:
        for i in range(6):
            out[i] = 0.0
        return
    r, f = E_R, E_F_I
    out[0] = st[r] * st[f] + st[r + 3] * st[f + 1] + st[r + 6] * st[f + 2]
    out[1] = st[r + 1] * st[f] + st[r + 4] * st[f + 1] + st[r + 7] * st[f + 2]
    out[2] = st[r + 2] * st[f] + st[r + 5] * st[f + 1] + st[r + 8] * st[f + 2]
    out[3], out[4], out[5] = st[E_TAU_B], st[E_TAU_B + 1], st[E_TAU_B + 2]


@njit(**_JIT)
def coupling_wrench(eta_rad, de, dde, w, dw, a, g, mc, W, pk):
    """W_m (6,) into ``W`` and [p_cm_B, dp_cm_B] (6,) into ``pk`` (``manipulator_kinematics`` +
    ``coupling_wrench_B`` on floats): w, dw, a, g (3,) in B; ``mc`` the M_* constants."""
    m = mc[M_MASS]
    cm0, cm1, cm2 = mc[M_COM], mc[M_COM + 1], mc[M_COM + 2]
    b0, b1, b2 = mc[M_P_BM], mc[M_P_BM + 1], mc[M_P_BM + 2]
    Jx, Jy, Jz = mc[M_J], mc[M_J + 1], mc[M_J + 2]
    c, s = math.cos(eta_rad), math.sin(eta_rad)
    # r = R_y(eta) com_M; p = p_BM + r; dp = de e_y x r; ddp = dde e_y x r + de^2 e_y x e_y x r
    r0, r1, r2 = c * cm0 + s * cm2, cm1, -s * cm0 + c * cm2
    p0, p1, p2 = b0 + r0, b1 + r1, b2 + r2
    de2 = de * de
    dp0, dp1, dp2 = de * r2, de * 0.0, de * -r0
    ddp0, ddp1, ddp2 = dde * r2 + de2 * -r0, dde * 0.0 + de2 * 0.0, dde * -r0 + de2 * -r2
    w0, w1, w2 = w[0], w[1], w[2]
    dw0, dw1, dw2 = dw[0], dw[1], dw[2]
    # a_rel = dw x p + w x (w x p) + 2 w x dp + ddp
    wp0, wp1, wp2 = w1 * p2 - w2 * p1, w2 * p0 - w0 * p2, w0 * p1 - w1 * p0
    ar0 = (dw1 * p2 - dw2 * p1) + (w1 * wp2 - w2 * wp1) + 2.0 * (w1 * dp2 - w2 * dp1) + ddp0
    ar1 = (dw2 * p0 - dw0 * p2) + (w2 * wp0 - w0 * wp2) + 2.0 * (w2 * dp0 - w0 * dp2) + ddp1
    ar2 = (dw0 * p1 - dw1 * p0) + (w0 * wp1 - w1 * wp0) + 2.0 * (w0 * dp1 - w1 * dp0) + ddp2
    # w_m = w + de e_y; dw_m = dw + dd_eta e_y + w x (d_eta e_y)
    wm0, wm1, wm2 = w0, w1 + de, w2
    dm0, dm1, dm2 = dw0 - de * w2, dw1 + dde, dw2 + de * w0
    # J_B = R_y J_M R_y^T (J_M diagonal)
    j00 = c * c * Jx + s * s * Jz
    j02 = c * -s * Jx + s * c * Jz
    j22 = s * s * Jx + c * c * Jz
    Jd0, Jd1, Jd2 = j00 * dm0 + j02 * dm2, Jy * dm1, j02 * dm0 + j22 * dm2
    Jm0, Jm1, Jm2 = j00 * wm0 + j02 * wm2, Jy * wm1, j02 * wm0 + j22 * wm2
    q0, q1, q2 = a[0] + g[0] + ar0, a[1] + g[1] + ar1, a[2] + g[2] + ar2
    W[0] = -m * ar0
    W[1] = -m * ar1
    W[2] = -m * ar2
    W[3] = -Jd0 - (wm1 * Jm2 - wm2 * Jm1) - m * (p1 * q2 - p2 * q1)
    W[4] = -Jd1 - (wm2 * Jm0 - wm0 * Jm2) - m * (p2 * q0 - p0 * q2)
    W[5] = -Jd2 - (wm0 * Jm1 - wm1 * Jm0) - m * (p0 * q1 - p1 * q0)
    pk[0], pk[1], pk[2], pk[3], pk[4], pk[5] = p0, p1, p2, dp0, dp1, dp2


@njit(inline="always", **_JIT)
def _rt(r, x0, x1, x2):
    """R^T x for row-major R (9,), as a tuple."""
    return (r[0] * x0 + r[3] * x1 + r[6] * x2, r[1] * x0 + r[4] * x1 + r[7] * x2, r[2] * x0 + r[5] * x1 + r[8] * x2)


@njit(inline="always", **_JIT)
def _r(r, x0, x1, x2):
    """R x for row-major R (9,), as a tuple."""
    return (r[0] * x0 + r[1] * x1 + r[2] * x2, r[3] * x0 + r[4] * x1 + r[5] * x2, r[6] * x0 + r[7] * x1 + r[8] * x2)


@njit(**_JIT)
def flight_update(state, packed, p, R, v_in, w_in, t, eta, eta_rate, omega_esc, ref, out):
    """One update of the control law: the errors, W_m, the observer, W_cmd and, inside the rotor box,
    the rotor speeds sqrt(A^-1 W_cmd) (``O_*`` of ``out``). ``state`` (SK_SIZE,) and ``packed``
    (PK_SIZE,) as laid out above. Inputs: the mocap pose ``p`` (3,) I, ``R`` (3, 3) R_IB, ``v_in`` (3,)
    I, ``w_in`` (3,) B; the encoder ``eta``, ``eta_rate``; the ESC speeds ``omega_esc`` (6,); the
    reference ``ref`` (R_SIZE,). Returns OK, SATURATED (the caller allocates W_cmd and sets
    S_W_ALLOC_PREV), or the input that was not finite (BAD_POSE, BAD_JOINT), or BAD_WRENCH."""
    st, est = state[:SK_EST], state[SK_EST:SK_WORK]
    prm, est_prm, mc = packed[:PK_EST], packed[PK_EST:PK_MC], packed[PK_MC:PK_A]
    r = R.ravel()
    if not math.isfinite(p[0] + p[1] + p[2] + r[0] + r[1] + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8]
                         + v_in[0] + v_in[1] + v_in[2] + w_in[0] + w_in[1] + w_in[2]):
        return BAD_POSE
    if st[S_HAS_T] == 0.0 or not t > st[S_T_PREV]:
        dt = prm[P_DT]
    else:
        dt = t - st[S_T_PREV]
    st[S_T_PREV], st[S_HAS_T] = t, 1.0

    # rotary joint: encoder angle and rate, acceleration by a filtered difference
    if st[S_HAS_ETA_RATE] != 0.0:
        raw = (eta_rate - st[S_ETA_RATE_PREV]) / dt
        a = dt / (prm[P_TAU_ETA] + dt)
        st[S_ETA_ACCEL] += a * (raw - st[S_ETA_ACCEL])
    st[S_ETA_RATE_PREV], st[S_HAS_ETA_RATE] = eta_rate, 1.0
    v0, v1, v2 = v_in[0], v_in[1], v_in[2]
    w0, w1, w2 = w_in[0], w_in[1], w_in[2]
    if prm[P_TAU_TWIST] > 0:
        if st[S_HAS_FILTER] == 0.0:
            st[S_HAS_FILTER] = 1.0
        else:
            a_f = dt / (prm[P_TAU_TWIST] + dt)
            v0 = st[S_V_F] + a_f * (v0 - st[S_V_F])
            v1 = st[S_V_F + 1] + a_f * (v1 - st[S_V_F + 1])
            v2 = st[S_V_F + 2] + a_f * (v2 - st[S_V_F + 2])
            w0 = st[S_W_F] + a_f * (w0 - st[S_W_F])
            w1 = st[S_W_F + 1] + a_f * (w1 - st[S_W_F + 1])
            w2 = st[S_W_F + 2] + a_f * (w2 - st[S_W_F + 2])
        st[S_V_F], st[S_V_F + 1], st[S_V_F + 2] = v0, v1, v2
        st[S_W_F], st[S_W_F + 1], st[S_W_F + 2] = w0, w1, w2

    # errors of Eq.FlightControl.5, in B
    rd = ref[R_R_D:R_R_D + 9]
    p_d, v_d, omega_d = ref[R_P_D:R_P_D + 3], ref[R_V_D:R_V_D + 3], ref[R_OMEGA_D:R_OMEGA_D + 3]
    a_d, domega_d = ref[R_A_D:R_A_D + 3], ref[R_DOMEGA_D:R_DOMEGA_D + 3]
    ep0, ep1, ep2 = _rt(r, p[0] - p_d[0], p[1] - p_d[1], p[2] - p_d[2])
    # attitude_error: 1/2 (R_d^T R - R^T R_d)^vee
    ea0 = ((rd[2] * r[1] + rd[5] * r[4] + rd[8] * r[7]) - (r[2] * rd[1] + r[5] * rd[4] + r[8] * rd[7])) * 0.5
    ea1 = ((rd[0] * r[2] + rd[3] * r[5] + rd[6] * r[8]) - (r[0] * rd[2] + r[3] * rd[5] + r[6] * rd[8])) * 0.5
    ea2 = ((rd[1] * r[0] + rd[4] * r[3] + rd[7] * r[6]) - (r[1] * rd[0] + r[4] * rd[3] + r[7] * rd[6])) * 0.5
    ev0, ev1, ev2 = _rt(r, v0 - v_d[0], v1 - v_d[1], v2 - v_d[2])
    o0, o1, o2 = _r(rd, omega_d[0], omega_d[1], omega_d[2])
    wd0, wd1, wd2 = _rt(r, o0, o1, o2)
    ew0, ew1, ew2 = w0 - wd0, w1 - wd1, w2 - wd2

    # virtual input of Eq.FlightControl.4: absolute acceleration of B (in B) and body angular acc.
    m = prm[P_MASS]
    kp, kv, J = P_KP, P_KV, P_J
    # the 3-vectors handed to coupling_wrench and estimator_update: views of the state's work rows
    work = state[SK_WORK:]
    a_star, dw_star, g_B, w, v = work[0:3], work[3:6], work[6:9], work[9:12], work[12:15]
    pk, P_rel, z = work[15:21], work[21:24], work[24:27]
    ad0, ad1, ad2 = _rt(r, a_d[0], a_d[1], a_d[2])
    a_star[0] = ad0 - (prm[kp] * ep0 + prm[kv] * ev0) / m
    a_star[1] = ad1 - (prm[kp + 1] * ep1 + prm[kv + 1] * ev1) / m
    a_star[2] = ad2 - (prm[kp + 2] * ep2 + prm[kv + 2] * ev2) / m
    o0, o1, o2 = _r(rd, domega_d[0], domega_d[1], domega_d[2])
    t0, t1, t2 = _rt(r, o0, o1, o2)
    dd0 = t0 - (w1 * wd2 - w2 * wd1)
    dd1 = t1 - (w2 * wd0 - w0 * wd2)
    dd2 = t2 - (w0 * wd1 - w1 * wd0)
    dw_star[0] = dd0 - (prm[kp + 3] * ea0 + prm[kv + 3] * ew0) / prm[J]
    dw_star[1] = dd1 - (prm[kp + 4] * ea1 + prm[kv + 4] * ew1) / prm[J + 1]
    dw_star[2] = dd2 - (prm[kp + 5] * ea2 + prm[kv + 5] * ew2) / prm[J + 2]
    g = prm[P_G]
    g_B[0], g_B[1], g_B[2] = r[6] * g, r[7] * g, r[8] * g

    # external wrench estimate with the wrench that acted over the last period
    if prm[P_TELEMETRY] != 0.0:
        A = np.ascontiguousarray(packed[PK_A:PK_A + 36]).reshape((6, 6))
        Wc = np.dot(A, omega_esc * omega_esc)  # the same BLAS product as numpy's A @ x
        if prm[P_TAU_BIAS] > 0 and st[S_HAS_LAST] != 0.0:
            a_b = dt / (prm[P_TAU_BIAS] + dt)
            for i in range(6):
                ab = st[S_ACT_BIAS + i]
                st[S_ACT_BIAS + i] = ab + a_b * (st[S_W_ALLOC_PREV + i] - Wc[i] - ab)
    else:
        Wc = st[S_W_ALLOC_PREV:S_W_ALLOC_PREV + 6].copy()
    W_m = out[O_W_M:O_W_M + 6]
    P_rel[:] = 0.0
    use_P = prm[P_COUPLING] != 0.0 and prm[P_DYNAMIC] != 0.0
    w[0], w[1], w[2] = w0, w1, w2
    if use_P:
        # W_m of Eq.FlightControl.0 at the commanded accelerations (it needs only a_star, dw_star)
        if not (math.isfinite(eta) and math.isfinite(eta_rate) and math.isfinite(st[S_ETA_ACCEL])):
            return BAD_JOINT
        coupling_wrench(eta, eta_rate, st[S_ETA_ACCEL], w, dw_star, a_star, g_B, mc, W_m, pk)
        mm = mc[M_MASS]
        q0 = (w1 * pk[2] - w2 * pk[1]) + pk[3]
        q1 = (w2 * pk[0] - w0 * pk[2]) + pk[4]
        q2 = (w0 * pk[1] - w1 * pk[0]) + pk[5]
        m0, m1, m2 = _r(r, q0, q1, q2)
        P_rel[0], P_rel[1], P_rel[2] = mm * m0, mm * m1, mm * m2
    elif prm[P_COUPLING] != 0.0:
        if not math.isfinite(eta):
            return BAD_JOINT
        z[:] = 0.0
        coupling_wrench(eta, 0.0, 0.0, z, z, z, g_B, mc, W_m, pk)
    else:
        W_m[:] = 0.0
    v[0], v[1], v[2] = v0, v1, v2
    W_e_hat = out[O_W_E_HAT:O_W_E_HAT + 6]
    # last tick's W_m
    estimator_update(est, est_prm, dt, v, r, w, Wc, st[S_W_M_PREV:S_W_M_PREV + 6], P_rel, use_P, W_e_hat)

    # feedback linearization, Eq.FlightControl.3 (C t_b + m v_b' = m a_B for the linear part)
    Jw0, Jw1, Jw2 = prm[J] * w0, prm[J + 1] * w1, prm[J + 2] * w2
    W = out[O_W_CMD:O_W_CMD + 6]
    W[0] = m * (a_star[0] + g_B[0]) - W_m[0]
    W[1] = m * (a_star[1] + g_B[1]) - W_m[1]
    W[2] = m * (a_star[2] + g_B[2]) - W_m[2]
    W[3] = prm[J] * dw_star[0] + (w1 * Jw2 - w2 * Jw1) - W_m[3]
    W[4] = prm[J + 1] * dw_star[1] + (w2 * Jw0 - w0 * Jw2) - W_m[4]
    W[5] = prm[J + 2] * dw_star[2] + (w0 * Jw1 - w1 * Jw0) - W_m[5]
    for i in range(6):
        if prm[P_ESTIMATOR] != 0.0:
            W[i] = W[i] - W_e_hat[i] + st[S_ACT_BIAS + i]
        else:
            W[i] = W[i] + st[S_ACT_BIAS + i]
    out[O_E_POS], out[O_E_POS + 1], out[O_E_POS + 2] = ep0, ep1, ep2
    out[O_E_ATT], out[O_E_ATT + 1], out[O_E_ATT + 2] = ea0, ea1, ea2
    out[O_E_VEL], out[O_E_VEL + 1], out[O_E_VEL + 2] = ev0, ev1, ev2
    out[O_E_W], out[O_E_W + 1], out[O_E_W + 2] = ew0, ew1, ew2
    if not math.isfinite(W[0] + W[1] + W[2] + W[3] + W[4] + W[5]):
        return BAD_WRENCH
    for i in range(6):
        st[S_W_M_PREV + i] = W_m[i]
    st[S_HAS_LAST] = 1.0
    # inverse allocation: exact A^-1 W inside the rotor box, else the caller's bounded solve
    x = np.dot(np.ascontiguousarray(packed[PK_A_INV:PK_A_INV + 36]).reshape((6, 6)), W.copy())
    for i in range(6):
        if not (x[i] >= prm[P_WSQ_MIN] and x[i] <= prm[P_WSQ_MAX]):
            return SATURATED
    for i in range(6):
        out[O_OMEGA + i] = math.sqrt(x[i])
        st[S_W_ALLOC_PREV + i] = W[i]
    return OK
