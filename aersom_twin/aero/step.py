"""The aerodynamics of a physics step: rotor thrust factors and the aerodynamic wrench on the body.

``aero_step`` combines the laws of rotor.py, proximity.py, body.py and vibration.py. The rotor thrust
itself stays the plant's (c_F omega^2 on the rotor actuators); the caller multiplies it by the returned
factor. The returned wrench is everything else: H-forces and unbalance forces at the hubs (with their
moments about the body point), rolling moments, airframe drag. ``aero_step`` is ``rotor_air_step`` (what
follows the airspeed) then ``vibration_step`` (what follows the rotor angles), which a plant may call at
different rates.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aersom_twin.aero.body import body_drag_B
from aersom_twin.aero.coefficients import (
    _JIT,
    C_BLADES,
    C_CDA_X,
    C_CDA_Y,
    C_CDA_Z,
    C_CE_CAP,
    C_CE_K1,
    C_CE_K2,
    C_CE_ON,
    C_CT0,
    C_GE_CAP,
    C_GE_ON,
    C_INFLOW_ON,
    C_KH,
    C_KROLL,
    C_RADIUS,
    C_RHO,
    C_RIPPLE,
    C_S2,
    C_THETA75,
    C_UNBALANCE,
)
from aersom_twin.aero.proximity import ceiling_effect_ratio, ground_effect_ratio
from aersom_twin.aero.rotor import inflow_thrust_factor
from aersom_twin.aero.vibration import blade_pass_factor_cos, disc_reference_axes, imbalance_force_cs


@njit(**_JIT)
def aero_step(coef, p_IR, z_IR, omega_rad_s, spin, phi_rad, p_IB, v_IB, omega_IB_B, R_IB, wind_rotor_I, wind_body_I,
              d_below_m, d_above_m, thrust_factor, induced_m_s, wake_axis_I, wrench_I, scratch=None, disc_axes_B=None):
    """Aerodynamics of one physics step. Inputs (SI; n = 6 rotors):

    1. ``coef`` (C_SIZE,): ``aero_coefficients(robot)``.
    2. ``p_IR`` (n, 3): rotor hub positions in I (m).
    3. ``z_IR`` (n, 3): unit rotor thrust axes in I.
    4. ``omega_rad_s`` (n,): rotor speeds (rad/s, >= 0; with the motor noise already applied).
    5. ``spin`` (n,): +-1, sign of each rotor's reaction torque along z (Eq.FlightDyn.6; geometry.spin).
    6. ``phi_rad`` (n,): rotor angles (rad; ``rotor_phase_step``), phase of unbalance and blade pass.
    7. ``p_IB`` (3,): the body point the torque is taken about, in I (m): the vehicle's centre of mass.
    8. ``v_IB`` (3,): velocity of that point in I (m/s).
    9. ``omega_IB_B`` (3,): body angular velocity expressed in B (rad/s; MuJoCo free-joint qvel[3:6]).
    10. ``R_IB`` (3, 3): rotation B -> I.
    11. ``wind_rotor_I`` (n, 3): air velocity at each hub in I (m/s; wind only, no own wake).
    12. ``wind_body_I`` (3,): air velocity at the body in I (m/s).
    13. ``d_below_m`` (n,): distance from each hub along -z_R (its wake side) to a surface (m; inf: none).
    14. ``d_above_m`` (n,): distance along +z_R (inflow side) to a surface (m; inf: none).
    Outputs, written in place:
    15. ``thrust_factor`` (n,): thrust / (c_F omega^2): inflow (translational lift, climb), ground and ceiling
        effect, blade-pass ripple.
    16. ``induced_m_s`` (n,): induced velocity at each disc (m/s), for ``wake_velocity_I``; read first as
        the last step's, where each rotor's inflow solve starts (not > 0: from hover inflow).
    17. ``wake_axis_I`` (n, 3): unit direction the wake leaves each disc, in I, for ``wake_velocity_I``.
    18. ``wrench_I`` (6,): [force (N); torque about p_IB (N m)] in I, thrust and reaction torque excluded.
    Airspeed everywhere is the local velocity minus the local air velocity. ``scratch`` (8, 3), optional:
    work space, so a caller stepping every millisecond saves the allocations. ``disc_axes_B`` (2, n, 3),
    optional: each disc's reference axes in B (``disc_reference_axes`` of ``z_BR`` with B's x and y axes),
    fixed on the airframe, so a caller stepping often rotates them instead of projecting every step (the
    same axes to ~1e-16).

    It is ``rotor_air_step`` (what follows the airspeed: inflow, proximity, drag) then ``vibration_step``
    (what follows the rotor angle: blade pass, unbalance); a plant may run the first at a lower rate.
    """
    if scratch is None:
        scratch = np.empty((8, 3))
    rotor_air_step(coef, p_IR, z_IR, omega_rad_s, spin, p_IB, v_IB, omega_IB_B, R_IB, wind_rotor_I, wind_body_I,
                   d_below_m, d_above_m, thrust_factor, induced_m_s, wake_axis_I, wrench_I, scratch)
    vibration_step(coef, p_IR, z_IR, omega_rad_s, phi_rad, p_IB, R_IB, thrust_factor, wrench_I, thrust_factor,
                   wrench_I, scratch, disc_axes_B)


@njit(**_JIT)
def rotor_air_step(coef, p_IR, z_IR, omega_rad_s, spin, p_IB, v_IB, omega_IB_B, R_IB, wind_rotor_I, wind_body_I,
                   d_below_m, d_above_m, thrust_factor, induced_m_s, wake_axis_I, wrench_I, scratch):
    """The part of ``aero_step`` that follows the airspeed (arguments as there; ``scratch`` (8, 3) required):
    ``thrust_factor`` without the blade-pass ripple (inflow, ground and ceiling effect), ``induced_m_s``,
    ``wake_axis_I``, and ``wrench_I`` without the unbalance (H-forces, rolling moments, airframe drag)."""
    rho, R = coef[C_RHO], coef[C_RADIUS]
    ct0, s2, th = coef[C_CT0], coef[C_S2], coef[C_THETA75]
    k_h, k_roll = coef[C_KH], coef[C_KROLL]
    inflow_on = coef[C_INFLOW_ON] != 0.0
    for i in range(6):
        wrench_I[i] = 0.0
    # body angular velocity in I
    w0 = R_IB[0, 0] * omega_IB_B[0] + R_IB[0, 1] * omega_IB_B[1] + R_IB[0, 2] * omega_IB_B[2]
    w1 = R_IB[1, 0] * omega_IB_B[0] + R_IB[1, 1] * omega_IB_B[1] + R_IB[1, 2] * omega_IB_B[2]
    w2 = R_IB[2, 0] * omega_IB_B[0] + R_IB[2, 1] * omega_IB_B[1] + R_IB[2, 2] * omega_IB_B[2]
    va, vp, F, vb = scratch[2], scratch[3], scratch[4], scratch[7]
    for j in range(p_IR.shape[0]):
        z = z_IR[j]
        r0, r1, r2 = p_IR[j, 0] - p_IB[0], p_IR[j, 1] - p_IB[1], p_IR[j, 2] - p_IB[2]
        # hub velocity v_IB + w x r, minus the air's
        va[0] = v_IB[0] + w1 * r2 - w2 * r1 - wind_rotor_I[j, 0]
        va[1] = v_IB[1] + w2 * r0 - w0 * r2 - wind_rotor_I[j, 1]
        va[2] = v_IB[2] + w0 * r1 - w1 * r0 - wind_rotor_I[j, 2]
        ax = va[0] * z[0] + va[1] * z[1] + va[2] * z[2]
        for i in range(3):
            vp[i] = va[i] - ax * z[i]
        V = math.sqrt(vp[0] * vp[0] + vp[1] * vp[1] + vp[2] * vp[2])
        om = omega_rad_s[j]
        if inflow_on:
            f, vi = inflow_thrust_factor(V, ax, om, R, ct0, s2, th, induced_m_s[j])  # from the last solve's
        else:
            f, vi = 1.0, om * R * math.sqrt(ct0 / 2.0)  # hover momentum theory
        # no surface on the axis (inf): the ratio is exactly 1, skip its divisions
        if coef[C_GE_ON] != 0.0 and d_below_m[j] < math.inf:
            f *= ground_effect_ratio(d_below_m[j], R, coef[C_GE_CAP], V, vi)
        if coef[C_CE_ON] != 0.0 and d_above_m[j] < math.inf:
            f *= ceiling_effect_ratio(d_above_m[j], R, coef[C_CE_K1], coef[C_CE_K2], coef[C_CE_CAP])
        thrust_factor[j] = f
        induced_m_s[j] = vi
        # the air leaves the disc with the airspeed reversed plus the induced velocity along -z
        e0, e1, e2 = -(va[0] + vi * z[0]), -(va[1] + vi * z[1]), -(va[2] + vi * z[2])
        en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        if en > 1e-9:
            wake_axis_I[j, 0], wake_axis_I[j, 1], wake_axis_I[j, 2] = e0 / en, e1 / en, e2 / en
        else:
            wake_axis_I[j, 0], wake_axis_I[j, 1], wake_axis_I[j, 2] = -z[0], -z[1], -z[2]
        # H-force opposing the in-plane airspeed at the hub, and the rolling moment
        for i in range(3):
            F[i] = -k_h * om * vp[i]
        for i in range(3):
            wrench_I[i] += F[i]
        wrench_I[3] += r1 * F[2] - r2 * F[1] + spin[j] * k_roll * om * vp[0]
        wrench_I[4] += r2 * F[0] - r0 * F[2] + spin[j] * k_roll * om * vp[1]
        wrench_I[5] += r0 * F[1] - r1 * F[0] + spin[j] * k_roll * om * vp[2]
    # airframe drag at the centre of mass, per body axis
    for i in range(3):
        vb[i] = (R_IB[0, i] * (v_IB[0] - wind_body_I[0]) + R_IB[1, i] * (v_IB[1] - wind_body_I[1])
                 + R_IB[2, i] * (v_IB[2] - wind_body_I[2]))
    body_drag_B(rho, coef[C_CDA_X], coef[C_CDA_Y], coef[C_CDA_Z], vb, F)
    for i in range(3):
        wrench_I[i] += R_IB[i, 0] * F[0] + R_IB[i, 1] * F[1] + R_IB[i, 2] * F[2]


@njit(**_JIT)
def vibration_step(coef, p_IR, z_IR, omega_rad_s, phi_rad, p_IB, R_IB, thrust_factor_air, wrench_air_I,
                   thrust_factor, wrench_I, scratch, disc_axes_B=None):
    """The part of ``aero_step`` that follows the rotor angles ``phi_rad``: ``thrust_factor`` (n,) =
    ``thrust_factor_air`` (``rotor_air_step``'s) times the blade-pass ripple, and ``wrench_I`` (6,) =
    ``wrench_air_I`` plus each hub's unbalance force with its moment about ``p_IB`` (the outputs may be
    the inputs). Other arguments as in ``aero_step``; ``scratch`` (8, 3) required."""
    unb = coef[C_UNBALANCE]
    x_B, y_B, F, yr = scratch[0], scratch[1], scratch[5], scratch[6]
    if disc_axes_B is None:  # B's axes in I, projected on each disc below
        for i in range(3):
            x_B[i] = R_IB[i, 0]
            y_B[i] = R_IB[i, 1]
    for i in range(6):
        wrench_I[i] = wrench_air_I[i]
    for j in range(p_IR.shape[0]):
        cos_phi, sin_phi = math.cos(phi_rad[j]), math.sin(phi_rad[j])  # one sincos for blade pass and unbalance
        thrust_factor[j] = thrust_factor_air[j] * blade_pass_factor_cos(coef[C_RIPPLE], coef[C_BLADES], cos_phi)
        if unb == 0.0:
            continue
        if disc_axes_B is None:
            disc_reference_axes(z_IR[j], x_B, y_B, F, yr)
        else:
            xb, yb = disc_axes_B[0, j], disc_axes_B[1, j]
            for i in range(3):
                F[i] = R_IB[i, 0] * xb[0] + R_IB[i, 1] * xb[1] + R_IB[i, 2] * xb[2]
                yr[i] = R_IB[i, 0] * yb[0] + R_IB[i, 1] * yb[1] + R_IB[i, 2] * yb[2]
        imbalance_force_cs(unb, omega_rad_s[j], cos_phi, sin_phi, F, yr, F)  # F: the x axis, then the force
        r0, r1, r2 = p_IR[j, 0] - p_IB[0], p_IR[j, 1] - p_IB[1], p_IR[j, 2] - p_IB[2]
        for i in range(3):
            wrench_I[i] += F[i]
        wrench_I[3] += r1 * F[2] - r2 * F[1]
        wrench_I[4] += r2 * F[0] - r0 * F[2]
        wrench_I[5] += r0 * F[1] - r1 * F[0]


@njit(**_JIT)
def rotor_frames_I(p_IB, R_IB, p_BR, z_BR, p_IR_out, z_IR_out):
    """Rotor hubs and thrust axes in I from their body-frame values: ``p_BR``, ``z_BR`` (n, 3) (B;
    vehicle.rotor_geometry) into ``p_IR_out``, ``z_IR_out`` (n, 3) (I). ``p_IB`` (3,) the body origin in I."""
    for j in range(p_BR.shape[0]):
        for i in range(3):
            p_IR_out[j, i] = p_IB[i] + R_IB[i, 0] * p_BR[j, 0] + R_IB[i, 1] * p_BR[j, 1] + R_IB[i, 2] * p_BR[j, 2]
            z_IR_out[j, i] = R_IB[i, 0] * z_BR[j, 0] + R_IB[i, 1] * z_BR[j, 1] + R_IB[i, 2] * z_BR[j, 2]
