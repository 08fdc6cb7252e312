"""Per-rotor aerodynamics (compiled): thrust factor from blade element + momentum inflow, H-force, rolling moment.

Every function takes floats and arrays only, so the plant's numba kernel can call it. Conventions:
``va`` is the airspeed of the rotor hub, its velocity relative to the local air (m/s, in I);
``z`` its unit thrust axis in I; the in-plane part ``va - (va.z) z`` drives H-force, rolling moment and
translational lift; the axial part ``va.z`` (> 0: the rotor climbs into the air) reduces the thrust.
"""

from __future__ import annotations

import math

from numba import njit

from aersom_twin.aero.coefficients import _JIT


@njit(**_JIT)
def inflow_thrust_factor(v_inplane_m_s, v_axial_m_s, omega_rad_s, radius_m, ct0, s2, theta75,
                         v_induced_guess_m_s=0.0):
    """Thrust at rotor speed ``omega_rad_s`` relative to the static thrust c_F omega^2, and the induced
    velocity (m/s), from uniform-inflow blade element + momentum theory (Leishman, Principles of Helicopter
    Aerodynamics, Ch. 3 and 5): C_T = s2 (theta75/3 (1 + 3/2 mu^2) - lambda/2) and
    lambda = lambda_c + C_T / (2 sqrt(mu^2 + lambda^2)), mu = V_inplane/(omega R), lambda_c = V_axial/(omega R).

    In-plane speed lowers the induced inflow, so thrust rises (translational lift); climbing into the air
    raises the inflow and lowers it. At zero airspeed the factor is 1 (theta75 is trimmed so, see
    coefficients.py). Outside momentum theory: descent faster than v_h (vortex ring state) is clamped to
    lambda_c = -lambda_h; climbing faster than the blade pitch speed (windmill state) gives 0.
    ``v_induced_guess_m_s`` > 0: where the solve starts (the same root, to 1e-14). Returns (factor,
    v_induced_m_s). Scalars in, scalars out.
    """
    omega_R = omega_rad_s * radius_m
    if not omega_R > 1e-9:
        return 1.0, 0.0
    mu = v_inplane_m_s / omega_R
    lam_c = v_axial_m_s / omega_R
    lam_h = math.sqrt(ct0 / 2.0)
    lam_c = max(lam_c, -lam_h)
    k = theta75 / 3.0 * (1.0 + 1.5 * mu * mu)
    lam_zero = 2.0 * k  # inflow at which the blades carry no thrust
    if lam_c >= lam_zero:
        return 0.0, 0.0
    # f(lambda) = lambda - lam_c - C_T / (2 q) is increasing on (0, lam_zero], negative at 0+, positive at
    # lam_zero: safeguarded Newton on that bracket
    lo, hi = 0.0, lam_zero
    # start from the hover inflow, or from a guess of the induced velocity (the last step's: one Newton step fewer)
    lam = min(max(lam_c + (lam_h if not v_induced_guess_m_s > 0.0 else v_induced_guess_m_s / omega_R), 1e-9), hi)
    for _ in range(60):
        ct = s2 * (k - 0.5 * lam)
        q = math.sqrt(mu * mu + lam * lam)
        f = lam - lam_c - ct / (2.0 * q)
        if f > 0.0:
            hi = lam
        else:
            lo = lam
        if abs(f) < 1e-14:
            break
        df = 1.0 + s2 / (4.0 * q) + ct * lam / (2.0 * q * q * q)
        nxt = lam - f / df
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        elif abs(f) < 1e-8:  # Newton converges quadratically: this step lands within ~1e-15, no check needed
            lam = nxt
            break
        lam = nxt
    ct = s2 * (k - 0.5 * lam)
    ct = max(ct, 0.0)
    return ct / ct0, (lam - lam_c) * omega_R


@njit(**_JIT)
def split_airspeed(va, z, vp_out):
    """In-plane part of airspeed ``va`` (3,) (I) for unit thrust axis ``z`` (3,) (I) into ``vp_out`` (3,);
    returns the axial component va.z (m/s)."""
    ax = va[0] * z[0] + va[1] * z[1] + va[2] * z[2]
    for i in range(3):
        vp_out[i] = va[i] - ax * z[i]
    return ax


@njit(**_JIT)
def rotor_drag_force(k_h, omega_rad_s, v_inplane, out):
    """H-force F = -k_h omega v_inplane (N, in I) into ``out`` (3,): proportional to rotor speed and in-plane
    airspeed ``v_inplane`` (3,) (m/s, I), opposing it (RotorPy's rotor drag, scaled in coefficients.py)."""
    for i in range(3):
        out[i] = -k_h * omega_rad_s * v_inplane[i]


@njit(**_JIT)
def rolling_moment(k_roll, omega_rad_s, spin, v_inplane, out):
    """Rolling moment M = spin k_roll omega v_inplane (N m, in I) into ``out`` (3,) (PX4 Gazebo motor model:
    -turning_direction k |omega| v_perp, with turning_direction = -spin: ``spin`` is the sign of the reaction
    torque along the thrust axis, Eq.FlightDyn.6). The advancing blade lifts more, rolling the disc about
    the in-plane velocity."""
    for i in range(3):
        out[i] = spin * k_roll * omega_rad_s * v_inplane[i]
