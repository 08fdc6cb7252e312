from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aersom_twin.geometry import rot_y, rot_z, transform
from aersom_twin.interfaces import frozen_new
from aersom_twin.params import PAPER_ROBOT, ManipulatorParams, SoftArmParams

_SMALL_ANGLE = 1e-7


@dataclass(frozen=True)
class ArcParams:
    """Constant-curvature configuration (Table_Symbol): ``curvature_1_m`` rho, ``phi_rad`` the
    bending direction in the x-y plane of S0, ``theta_rad`` the bending angle, ``length_m`` the
    arc length of the centre line (mean chamber length)."""

    curvature_1_m: float
    phi_rad: float
    theta_rad: float
    length_m: float

    @property
    def radius_m(self) -> float:
        return math.inf if self.curvature_1_m == 0.0 else 1.0 / self.curvature_1_m


def _sinc_half(theta: float) -> float:
    """(theta/2) / sin(theta/2), smooth through 0."""
    h = 0.5 * theta
    return 1.0 + h * h / 6.0 if abs(h) < 1e-4 else h / math.sin(h)


def arc_from_lengths(lengths_m: np.ndarray, params: SoftArmParams = PAPER_ROBOT.soft_arm) -> ArcParams:
    """Chamber lengths (3,) -> arc parameters (Eq.ForwardKin.2-4), phi by atan2."""
    l1, l2, l3 = np.asarray(lengths_m, dtype=float).tolist()
    h = params.chamber_radius_h_m
    # l1^2+l2^2+l3^2-l1l2-l1l3-l2l3 written as a sum of squares: exactly 0 when straight
    q = 0.5 * ((l1 - l2) ** 2 + (l2 - l3) ** 2 + (l1 - l3) ** 2)
    s = math.sqrt(q)
    total = l1 + l2 + l3
    if total <= 0.0:
        raise ValueError(f"chamber lengths must be positive, got {lengths_m!r}")
    theta = 2.0 * s / (3.0 * h)
    rho = 2.0 * s / (h * total)
    phi = math.atan2(math.sqrt(3.0) * (l2 + l3 - 2.0 * l1), 3.0 * (l2 - l3)) if theta > _SMALL_ANGLE else 0.0
    return frozen_new(ArcParams, curvature_1_m=rho, phi_rad=phi, theta_rad=theta, length_m=total / 3.0)


def lengths_from_arc(arc: ArcParams, params: SoftArmParams = PAPER_ROBOT.soft_arm) -> np.ndarray:
    """Arc parameters -> chamber lengths (3,) (Eq.IKArm.4, written with r*theta = arc length)."""
    h = params.chamber_radius_h_m
    betas = params.chamber_angles_rad
    return np.array([arc.length_m - arc.theta_rad * h * math.cos(b - arc.phi_rad) for b in betas])


def tip_from_arc(arc: ArcParams) -> tuple[np.ndarray, np.ndarray]:
    """Arc parameters -> (R_S0S1 (3, 3), p_S0S1 (3,)) (Eq.ForwardKin.5-7).

    p = r [c_phi (1 - c_theta), s_phi (1 - c_theta), s_theta] written as L * (...)/theta so the
    straight arm (theta -> 0) has no division by zero.
    """
    th, ph, L = arc.theta_rad, arc.phi_rad, arc.length_m
    if abs(th) < 1e-5:
        one_minus_c_over_th = th / 2.0 - th**3 / 24.0
        s_over_th = 1.0 - th * th / 6.0
    else:
        one_minus_c_over_th = (1.0 - math.cos(th)) / th
        s_over_th = math.sin(th) / th
    p = L * np.array([math.cos(ph) * one_minus_c_over_th, math.sin(ph) * one_minus_c_over_th, s_over_th])
    R = rot_z(ph) @ rot_y(th) @ rot_z(-ph)
    return R, p


def arc_from_tip(p_S0S1: np.ndarray) -> ArcParams:
    """Tip position (3,) in S0 -> arc parameters (Eq.IKArm.1-3).

    theta = 2 atan2(d, z) with d = sqrt(x^2 + y^2) equals Eq.IKArm.3's acos(1 - rho d) where that
    is defined, and also covers bends past 180 deg and the straight case d = 0.
    """
    x, y, z = np.asarray(p_S0S1, dtype=float).tolist()
    d = math.hypot(x, y)
    chord = math.hypot(d, z)
    if chord <= 0.0:
        raise ValueError("tip position at the arm base has no arc")
    theta = 2.0 * math.atan2(d, z)
    phi = math.atan2(y, x) if d > 0.0 else 0.0
    rho = 2.0 * d / (chord * chord)
    length = chord * _sinc_half(theta)
    return frozen_new(ArcParams, curvature_1_m=rho, phi_rad=phi, theta_rad=theta, length_m=length)


def forward_kinematics(
    lengths_m: np.ndarray, params: SoftArmParams = PAPER_ROBOT.soft_arm
) -> tuple[np.ndarray, np.ndarray]:
    """Chamber lengths (3,) -> (R_S0S1, p_S0S1)."""
    return tip_from_arc(arc_from_lengths(lengths_m, params))


def inverse_kinematics(p_S0S1: np.ndarray, params: SoftArmParams = PAPER_ROBOT.soft_arm) -> np.ndarray:
    """Tip position (3,) in S0 -> chamber lengths (3,) (Eq.IKArm.1-4)."""
    return lengths_from_arc(arc_from_tip(p_S0S1), params)


def lengths_admissible(
    lengths_m: np.ndarray, params: SoftArmParams = PAPER_ROBOT.soft_arm, tol_m: float = 1e-9
) -> bool:
    lo, hi = params.chamber_length_min_m, params.chamber_length_max_m
    return bool(np.all(lengths_m >= lo - tol_m) and np.all(lengths_m <= hi + tol_m))


def T_MS0(params: ManipulatorParams = PAPER_ROBOT.manipulator) -> np.ndarray:
    """Arm base S0 in the rotary frame M: at the end of the link along x_M, with z_S0 = x_M."""
    return transform(rot_y(math.pi / 2.0), np.array([params.link_length_m, 0.0, 0.0]))


def T_BM(eta_rad: float, params: ManipulatorParams = PAPER_ROBOT.manipulator) -> np.ndarray:
    """Rotary joint frame M in B: the joint turns about y_B, so the arm sweeps the body x-z plane.
    eta = 0: arm horizontal along +x_B; eta = -90 deg: arm pointing up (Robust Flight / End Tracking tests)."""
    return transform(rot_y(eta_rad), np.asarray(params.p_BM_m))


def whole_body_fk(
    p_IB: np.ndarray,
    R_IB: np.ndarray,
    eta_rad: float,
    lengths_m: np.ndarray,
    T_S1E: np.ndarray | None = None,
    manipulator: ManipulatorParams = PAPER_ROBOT.manipulator,
    arm: SoftArmParams = PAPER_ROBOT.soft_arm,
) -> np.ndarray:
    """T_IE = T_IB T_BM T_ME with T_ME = T_MS0 T_S0S1 T_S1E (Eq.ForwardKin.1-1/1-2). Returns (4, 4)."""
    R_S0S1, p_S0S1 = forward_kinematics(lengths_m, arm)
    T = transform(R_IB, p_IB) @ T_BM(eta_rad, manipulator) @ T_MS0(manipulator) @ transform(R_S0S1, p_S0S1)
    return T if T_S1E is None else T @ T_S1E
