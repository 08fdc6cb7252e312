"""Manipulator coupling wrench W_m of Eq.FlightControl.0 (rotary mechanism + soft arm, lumped).

The rotating assembly (mass m_m, inertia J_m about its centre of mass, expressed in M) turns about
y_B at the rotary joint. Its centre of mass in B is p_cm = p_BM + R_y(eta) com_M. The vehicle's
Newton-Euler equations (Eq.FlightDyn.1) use the total mass m_s for translation and the vehicle
inertia J_b for rotation, so the manipulator adds, about B's origin and in B:

    a_rel = dw x p + w x (w x p) + 2 w x dp + ddp                 (CoM acceleration relative to B)
    F_m   = - m_m a_rel
    tau_m = - J_m^B dw_m - w_m x J_m^B w_m - m_m p x (a_B + g_B + a_rel)

with w_m = w + deta y_B, dw_m = dw + dd_eta y_B + w x deta y_B, a_B = R_BI p''_IB and
g_B = R_BI g e_3. These are the terms of Eq.FlightControl.0 (the J_m-dot term is the rotation of
J_m^B with the joint, here carried by w_m); the signs are the reaction of the manipulator on the
vehicle for an inertial frame with z up (the paper moves W_m to the right-hand side of
Eq.FlightDyn.1, so a mass hanging at +x_B gives a positive pitch torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from aersom_twin.control.flight import _kernel as _k
from aersom_twin.control.flight._fast import cross
from aersom_twin.params import PAPER_ROBOT, ManipulatorParams


@dataclass(frozen=True, kw_only=True)
class ManipulatorKinematics:
    """Centre of mass of the rotating assembly in B and its rates relative to B (all (3,), m, m/s,
    m/s^2), the joint rotation R_BM (3, 3) and the joint's relative rate/acceleration about y_B."""

    p_cm_B: np.ndarray
    dp_cm_B: np.ndarray
    ddp_cm_B: np.ndarray
    R_BM: np.ndarray
    eta_rate_rad_s: float
    eta_accel_rad_s2: float


def manipulator_kinematics(
    eta_rad: float, eta_rate_rad_s: float, eta_accel_rad_s2: float, params: ManipulatorParams = PAPER_ROBOT.manipulator
) -> ManipulatorKinematics:
    """CoM of the rotating assembly for the rotary angle eta and its two derivatives."""
    for name, v in (("eta_rad", eta_rad), ("eta_rate_rad_s", eta_rate_rad_s), ("eta_accel_rad_s2", eta_accel_rad_s2)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")
    c, s = math.cos(eta_rad), math.sin(eta_rad)
    R_BM = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    r = R_BM @ _com_M(params)  # joint -> CoM, in B
    # d/dt (R_y(eta) r_M) = deta e_y x r ; e_y x r = (r_z, 0, -r_x)
    ey_x_r = np.array([r[2], 0.0, -r[0]])
    ey_x_ey_x_r = np.array([-r[0], 0.0, -r[2]])
    return ManipulatorKinematics(
        p_cm_B=_p_BM(params) + r,
        dp_cm_B=eta_rate_rad_s * ey_x_r,
        ddp_cm_B=eta_accel_rad_s2 * ey_x_r + eta_rate_rad_s**2 * ey_x_ey_x_r,
        R_BM=R_BM,
        eta_rate_rad_s=float(eta_rate_rad_s),
        eta_accel_rad_s2=float(eta_accel_rad_s2),
    )


@lru_cache(maxsize=8)
def _inertia_M(params: ManipulatorParams) -> np.ndarray:
    return np.diag(params.inertia_kgm2)


@lru_cache(maxsize=8)
def _p_BM(params: ManipulatorParams) -> np.ndarray:
    return np.asarray(params.p_BM_m, dtype=float)


@lru_cache(maxsize=8)
def _com_M(params: ManipulatorParams) -> np.ndarray:
    return np.asarray(params.com_M_m, dtype=float)


def coupling_wrench_B(
    kin: ManipulatorKinematics,
    omega_B: np.ndarray,
    domega_B: np.ndarray,
    a_B: np.ndarray,
    g_B: np.ndarray,
    params: ManipulatorParams = PAPER_ROBOT.manipulator,
) -> np.ndarray:
    """W_m = [F_m; tau_m] (6,) in B about B's origin (Eq.FlightControl.0).

    ``omega_B``/``domega_B`` (3,) body rate and angular acceleration in B; ``a_B`` (3,) absolute
    acceleration of B's origin expressed in B; ``g_B`` (3,) = R_BI g e_3 (gravity magnitude along
    the inertial up axis, in B).
    """
    m = params.mass_kg
    J_M = _inertia_M(params)
    w = np.asarray(omega_B, dtype=float)
    dw = np.asarray(domega_B, dtype=float)
    p, dp, ddp = kin.p_cm_B, kin.dp_cm_B, kin.ddp_cm_B
    a_rel = cross(dw, p) + cross(w, cross(w, p)) + 2.0 * cross(w, dp) + ddp
    F = -m * a_rel
    de, dde = kin.eta_rate_rad_s, kin.eta_accel_rad_s2
    w_m = w + np.array((0.0, de, 0.0))
    # dw_m = dw + dd_eta e_y + w x (d_eta e_y); w x e_y = (-w_z, 0, w_x)
    dw_m = dw + np.array((-de * w[2], dde, de * w[0]))
    R = kin.R_BM
    J_B = R @ J_M @ R.T
    tau = -(J_B @ dw_m) - cross(w_m, J_B @ w_m) - m * cross(p, np.asarray(a_B) + np.asarray(g_B) + a_rel)
    return np.concatenate([F, tau])


def _manipulator_consts(params: ManipulatorParams) -> tuple:
    """(``params``, the ``_kernel.M_*`` constants of ``params`` (10,)) for ``_coupling_wrench_f`` and
    the compiled flight update (computed once per controller)."""
    mc = np.zeros(_k.M_SIZE)
    mc[_k.M_MASS] = float(params.mass_kg)
    mc[_k.M_COM:_k.M_COM + 3] = [float(x) for x in params.com_M_m]
    mc[_k.M_P_BM:_k.M_P_BM + 3] = [float(x) for x in params.p_BM_m]
    mc[_k.M_J:_k.M_J + 3] = [float(x) for x in params.inertia_kgm2]
    return params, mc


def _coupling_wrench_f(
    eta_rad: float, de: float, dde: float, w, dw, a, g, consts: tuple
) -> tuple[list[float], list[float]]:
    """``manipulator_kinematics`` + ``coupling_wrench_B`` through the compiled 200 Hz arithmetic
    (``_kernel.coupling_wrench``): w, dw, a, g sequences of 3 floats; ``consts`` from
    ``_manipulator_consts``. Returns (W_m as 6 floats, [p_cm_B, dp_cm_B] as 6 floats)."""
    params, mc = consts
    if not (math.isfinite(eta_rad) and math.isfinite(de) and math.isfinite(dde)):
        manipulator_kinematics(eta_rad, de, dde, params)  # raises the ValueError naming the input
    W, pk = np.zeros(6), np.zeros(6)
    v3 = lambda x: np.asarray(x, dtype=float).reshape(3)  # noqa: E731
    _k.coupling_wrench(float(eta_rad), float(de), float(dde), v3(w), v3(dw), v3(a), v3(g), mc, W, pk)
    return W.tolist(), pk.tolist()


__all__ = ["ManipulatorKinematics", "coupling_wrench_B", "manipulator_kinematics"]
