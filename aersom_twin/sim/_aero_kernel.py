"""The twin's aerodynamics per physics step (numba, nopython), called by ``_kernels.twin_steps``
when the twin flies in air: motor-speed noise, the wind at the rotor hubs and the body, ``aero_step``
in its two parts (``rotor_air_step`` every ``P_AIR_PERIOD``: thrust factors, induced velocities, wake
axes, the wrench that follows the airspeed; ``vibration_step`` every step: blade pass and unbalance), the
rotor thrust c_F omega_eff^2 thrust_factor on the rotor actuators, the wrench at the vehicle's centre of
mass and the cross-flow drag of the arm's segments and the tool in wind plus rotor wake (both as
generalized forces in ``qfrc_applied``: ``add_wrench_qfrc``), and the rotor angles. ``AeroArrays`` is the
record it works on, every quantity by name, over ``AeroBlocks``, the same memory in 14 arrays and
``d_free``, which the call passes by address (``aero_tables``; ``aero_blocks_at`` and ``aero_views`` name
the parts again inside the compiled code). ``sim/aero_plant.py`` owns both.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from aersom_twin.aero import (
    cylinder_drag_I,
    motor_noise_step,
    rotor_air_step,
    rotor_frames_I,
    rotor_phase_step,
    vibration_step,
    wake_velocity_I,
    wind_at,
)
from aersom_twin.aero.coefficients import C_RADIUS, C_RHO, C_SIZE, C_WAKE_CORE, C_WAKE_GROWTH
from aersom_twin.aero.wind import WP_SHEAR, WP_TURB, WP_V
from aersom_twin.sim._mjlib import mj_rayMesh, mju_rayGeom
from aersom_twin.sim._views import INT, f8c1_at, f8c2_at, i4c2_at, i8c1_at, int_at, pack

_JIT = dict(cache=True, error_model="numpy")
_MESH = 7  # mjtGeom.mjGEOM_MESH

# AeroArrays.prm indices: motor-noise a and sigma, arm drag coefficient, next ray cast time, ray period,
# next refresh of what follows the airspeed (rotor_air_step, the wind, the wake at the arm), its period
P_NOISE_A, P_NOISE_SIGMA, P_ARM_CD, P_T_RAY, P_RAY_PERIOD, P_T_AIR, P_AIR_PERIOD, P_SIZE = range(8)


class AeroArrays(NamedTuple):
    """What ``aero_step_plant`` works on, every quantity by name: inside the loop ``aero_views(aero_blocks_at(table))``
    over the blocks' memory, in Python ``aero_arrays_of(blocks)`` (the telemetry)."""

    d_free: int  # the vehicle's free joint: first dof
    coef: np.ndarray  # (C_SIZE,) aero.aero_coefficients(robot)
    prm: np.ndarray  # (P_SIZE,)
    p_BR: np.ndarray  # (6, 3) rotor hubs in B
    z_BR: np.ndarray  # (6, 3) rotor thrust axes in B
    spin: np.ndarray  # (6,) +-1
    disc_axes_B: np.ndarray  # (2, 6, 3) each disc's reference axes x, y in B (aero.disc_reference_axes)
    wp: np.ndarray  # WindField.kernel_arrays()
    table: np.ndarray
    gusts: np.ndarray
    noise_state: np.ndarray  # (6,) motor-speed noise n_j (omega_eff = omega (1 + n_j))
    normals: np.ndarray  # (rows, 6) standard normals drawn ahead
    noise_i: np.ndarray  # (1,) int64: rows used
    phi: np.ndarray  # (6,) rotor angles (rad)
    d_below: np.ndarray  # (6,) ray-cast distances (m; inf: nothing), along -z_R and +z_R
    d_above: np.ndarray
    rotor_site: np.ndarray  # (6,) int64: the rotor hubs' sites
    surfaces: np.ndarray  # (k, 2) int32: (geom, geom type) of the surfaces the rays see
    site_xmat: np.ndarray  # MjData.site_xmat, geom_xpos, geom_xmat, MjModel.geom_size (views)
    geom_xpos: np.ndarray
    geom_xmat: np.ndarray
    geom_size: np.ndarray
    el_body: np.ndarray  # (n,) int64: body of each arm / tool drag element
    el_dof: np.ndarray  # (n,) int64: the last dof of its body's chain (add_wrench_qfrc)
    dof_parent: np.ndarray  # (nv,) int64: MjModel.dof_parentid
    vehicle_dof: int  # the last dof of the vehicle's chain
    cdof: np.ndarray  # MjData.cdof (nv, 6), qfrc_applied (nv,) (views)
    qfrc: np.ndarray
    el_p: np.ndarray  # (n, 3) element centre in its body's frame
    el_axis: np.ndarray  # (n, 3) unit element axis in its body's frame
    el_wake: np.ndarray  # (n, 3) the rotors' wake velocity at each element's centre (m/s, I), as last refreshed
    el_len: np.ndarray  # (n,) m
    el_diam: np.ndarray  # (n,) m
    cvel: np.ndarray  # MjData.cvel, subtree_com (views): element velocities
    subtree_com: np.ndarray
    # outputs of the last step (telemetry) and scratch
    omega: np.ndarray  # (6,) the motors' state of the step (rad/s)
    omega_eff: np.ndarray  # (6,) with the speed noise
    thrust_factor: np.ndarray  # (6,) with the blade-pass ripple (this step's)
    thrust_factor_air: np.ndarray  # (6,) without it (the last refresh's: aero.rotor_air_step)
    omega_air: np.ndarray  # (6,) omega_eff at the last refresh
    induced: np.ndarray  # (6,) (the last refresh's)
    wake_axis: np.ndarray  # (6, 3)
    wrench_I: np.ndarray  # (6,) aero_step's wrench about the vehicle's centre of mass, in I (this step's)
    wrench_air_I: np.ndarray  # (6,) its part without the unbalance (the last refresh's)
    arm_F_I: np.ndarray  # (3,) total drag on the arm and tool, in I
    wind_body_I: np.ndarray  # (3,)
    airspeed_B: np.ndarray  # (3,) the vehicle's velocity minus the wind, in B
    p_IR: np.ndarray  # (6, 3) scratch
    z_IR: np.ndarray
    wind_rotor: np.ndarray
    R_IB: np.ndarray  # (3, 3)
    tmp: np.ndarray  # (4, 3)
    scratch: np.ndarray  # (8, 3) aero_step's


# AeroBlocks.floats parts: flat (the coefficients, prm, then wrench_I and wrench_air_I), rot6 rows (one (6,)
# per rotor quantity), rot63 slabs (6, 3), vec3 first rows of each (k, 3) part, then the drag elements'
# vectors (3, n, 3) and sizes (2, n) and the noise draws (rows, 6)
(R6_SPIN, R6_NOISE, R6_PHI, R6_D_BELOW, R6_D_ABOVE, R6_OMEGA, R6_OMEGA_EFF, R6_THRUST_FACTOR, R6_INDUCED,
 R6_THRUST_FACTOR_AIR, R6_OMEGA_AIR, R6_SIZE) = range(12)
(R63_P_BR, R63_Z_BR, R63_WAKE_AXIS, R63_P_IR, R63_Z_IR, R63_WIND_ROTOR, R63_DISC_X_B, R63_DISC_Y_B,
 R63_SIZE) = range(9)
V3_R_IB, V3_TMP, V3_SCRATCH, V3_ARM_F, V3_WIND_BODY, V3_AIRSPEED, V3_SIZE = 0, 3, 7, 15, 16, 17, 18
FLAT_PRM, FLAT_WRENCH, FLAT_WRENCH_AIR, FLAT_SIZE = C_SIZE, C_SIZE + P_SIZE, C_SIZE + P_SIZE + 6, C_SIZE + P_SIZE + 12
F_ROT6 = FLAT_SIZE
F_ROT63 = F_ROT6 + 6 * R6_SIZE
F_VEC3 = F_ROT63 + 18 * R63_SIZE
F_ELEMENTS = F_VEC3 + 3 * V3_SIZE  # then 9 n element vectors, 2 n element sizes, 6 rows normals
# AeroBlocks.ints: the element count n, the noise rows, the rows used (noise_i), the rotor sites (6), the dof
# count nv, the vehicle's last dof, then the elements' bodies and their last dofs (2, n), and the dofs'
# parents (nv,)
I_N, I_ROWS, I_NOISE, I_ROTOR_SITE, I_NV, I_VEHICLE_DOF, I_ELEMENTS = 0, 1, 2, 3, 9, 10, 11


class AeroBlocks(NamedTuple):
    """``AeroArrays``' memory as the kernel call takes it: the plant's own quantities in one float64 and one
    int64 array (parts above), the rest as their owners hold them (``aero_arrays_of`` names the parts)."""

    d_free: int
    floats: np.ndarray  # (F_ELEMENTS + 11 n + 6 rows,)
    ints: np.ndarray  # (I_ELEMENTS + 2 n + nv,) int64
    surfaces: np.ndarray  # (k, 2) int32
    wp: np.ndarray  # WindField.kernel_arrays()
    table: np.ndarray
    gusts: np.ndarray
    site_xmat: np.ndarray  # MjData / MjModel views
    geom_xpos: np.ndarray
    geom_xmat: np.ndarray
    geom_size: np.ndarray
    cvel: np.ndarray
    subtree_com: np.ndarray
    cdof: np.ndarray
    qfrc: np.ndarray  # MjData.qfrc_applied: the air's alone (nothing else in the twin writes it)


def aero_blocks(d_free: int, coef, prm, wp, table, gusts, normal_rows: int, rotor_site, surfaces, site_xmat,
                geom_xpos, geom_xmat, geom_size, cvel, subtree_com, cdof, qfrc, dof_parent, vehicle_dof: int,
                n_elements: int) -> AeroBlocks:
    """Fresh blocks (zeros but the coefficients, prm, the rotor sites, the dofs' chains and the sizes; the
    caller fills the rest through ``aero_arrays_of``'s views), with the given arrays shared."""
    n, nv = n_elements, len(dof_parent)
    floats = np.zeros(F_ELEMENTS + 11 * n + 6 * normal_rows)
    ints = np.zeros(I_ELEMENTS + 2 * n + nv, np.int64)
    floats[:C_SIZE], floats[FLAT_PRM:FLAT_WRENCH] = coef, prm
    ints[I_N], ints[I_ROWS], ints[I_ROTOR_SITE:I_NV] = n, normal_rows, rotor_site
    ints[I_NV], ints[I_VEHICLE_DOF], ints[I_ELEMENTS + 2 * n:] = nv, vehicle_dof, dof_parent
    return AeroBlocks(d_free, floats, ints, surfaces, wp, table, gusts, site_xmat, geom_xpos, geom_xmat, geom_size,
                      cvel, subtree_com, cdof, qfrc)


def aero_arrays_of(b: AeroBlocks) -> AeroArrays:
    """The ``AeroArrays`` of views into ``b``: every quantity by name, no copies (numpy or numba alike)."""
    f, i = b.floats, b.ints
    n, rows, nv = i[I_N], i[I_ROWS], i[I_NV]
    rot6 = f[F_ROT6:F_ROT63].reshape((R6_SIZE, 6))
    rot63 = f[F_ROT63:F_VEC3].reshape((R63_SIZE, 6, 3))
    vec3 = f[F_VEC3:F_ELEMENTS].reshape((V3_SIZE, 3))
    el_vec = f[F_ELEMENTS:F_ELEMENTS + 9 * n].reshape((3, n, 3))
    el_size = f[F_ELEMENTS + 9 * n:F_ELEMENTS + 11 * n].reshape((2, n))
    normals = f[F_ELEMENTS + 11 * n:F_ELEMENTS + 11 * n + 6 * rows].reshape((rows, 6))
    el_index = i[I_ELEMENTS:I_ELEMENTS + 2 * n].reshape((2, n))
    return AeroArrays(
        b.d_free, f[:C_SIZE], f[FLAT_PRM:FLAT_WRENCH], rot63[R63_P_BR], rot63[R63_Z_BR], rot6[R6_SPIN],
        rot63[R63_DISC_X_B:R63_DISC_Y_B + 1], b.wp, b.table, b.gusts, rot6[R6_NOISE], normals,
        i[I_NOISE:I_NOISE + 1], rot6[R6_PHI], rot6[R6_D_BELOW], rot6[R6_D_ABOVE], i[I_ROTOR_SITE:I_NV],
        b.surfaces, b.site_xmat, b.geom_xpos, b.geom_xmat, b.geom_size, el_index[0], el_index[1],
        i[I_ELEMENTS + 2 * n:I_ELEMENTS + 2 * n + nv], i[I_VEHICLE_DOF], b.cdof, b.qfrc, el_vec[0],
        el_vec[1], el_vec[2], el_size[0], el_size[1], b.cvel, b.subtree_com, rot6[R6_OMEGA], rot6[R6_OMEGA_EFF],
        rot6[R6_THRUST_FACTOR], rot6[R6_THRUST_FACTOR_AIR], rot6[R6_OMEGA_AIR], rot6[R6_INDUCED],
        rot63[R63_WAKE_AXIS], f[FLAT_WRENCH:FLAT_WRENCH_AIR], f[FLAT_WRENCH_AIR:FLAT_SIZE], vec3[V3_ARM_F],
        vec3[V3_WIND_BODY], vec3[V3_AIRSPEED], rot63[R63_P_IR], rot63[R63_Z_IR], rot63[R63_WIND_ROTOR],
        vec3[V3_R_IB:V3_TMP], vec3[V3_TMP:V3_SCRATCH], vec3[V3_SCRATCH:V3_ARM_F],
    )


aero_views = njit(inline="always", **_JIT)(aero_arrays_of)  # the same, inside twin_steps

# AeroBlocks' fields for _views.pack
AERO_KINDS = (INT, "f8c1", "i8c1", "i4c2", "f8c1", "f8c2", "f8c2", "f8c2", "f8c2", "f8c2", "f8c2", "f8c2", "f8c2",
              "f8c2", "f8c1")


def aero_tables(b: AeroBlocks) -> tuple[np.ndarray, tuple]:
    """(table, the arrays kept) of ``b`` for ``twin_steps`` (``_views.pack``: one array to pass, not 14)."""
    table, _, kept = pack(tuple(b), AERO_KINDS)
    return table, kept


@njit(inline="always", **_JIT)
def aero_blocks_at(t):
    """The ``AeroBlocks`` of ``aero_tables``' table, views of the same memory."""
    return AeroBlocks(int_at(t, 0), f8c1_at(t, 1), i8c1_at(t, 2), i4c2_at(t, 3), f8c1_at(t, 4), f8c2_at(t, 5),
                      f8c2_at(t, 6), f8c2_at(t, 7), f8c2_at(t, 8), f8c2_at(t, 9), f8c2_at(t, 10), f8c2_at(t, 11),
                      f8c2_at(t, 12), f8c2_at(t, 13), f8c1_at(t, 14))


@njit(**_JIT)
def _quat_mat(qpos, q, out):
    w, x, y, z = qpos[q], qpos[q + 1], qpos[q + 2], qpos[q + 3]
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@njit(**_JIT)
def add_wrench_qfrc(dof, dof_parent, cdof, c, p, F0, F1, F2, T0, T1, T2, qfrc):
    """``qfrc`` (nv,) += the generalized force of a wrench on a body: force (F0, F1, F2) in I acting at ``p``
    (3,) in I plus a torque (T0, T1, T2) in I, J_p^T F + J_r^T T, what MuJoCo's ``mj_applyFT`` adds, without its
    dense Jacobians. ``dof``: the last dof of the body's chain (-1: none), ``dof_parent`` (nv,) MjModel.dof_parentid;
    ``cdof`` (nv, 6) MjData.cdof, each dof's motion [angular; linear] at ``c`` (3,), the tree's
    ``subtree_com`` of its root: a dof moves p at v + w x (p - c), so its force is v.F + w.(T + (p - c) x F)."""
    r0, r1, r2 = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    M0 = T0 + r1 * F2 - r2 * F1
    M1 = T1 + r2 * F0 - r0 * F2
    M2 = T2 + r0 * F1 - r1 * F0
    while dof >= 0:
        cd = cdof[dof]
        qfrc[dof] += cd[0] * M0 + cd[1] * M1 + cd[2] * M2 + cd[3] * F0 + cd[4] * F1 + cd[5] * F2
        dof = dof_parent[dof]


@njit(inline="always", **_JIT)  # into twin_steps: the record unpacked once per run of steps
def aero_step_plant(t, dt, ar, omega, ctrl_rotor, c_F, qpos, qvel, q_free, vehicle, xpos, xmat, xipos):
    """One physics step's aerodynamics at time ``t`` on ``ar`` (an ``AeroArrays``): sets
    the rotor actuators ``ctrl_rotor`` (6,) to c_F omega_eff^2 thrust_factor and the aerodynamic
    forces as generalized forces in ``ar.qfrc`` (MjData.qfrc_applied, renewed every step: a force on a
    body deep in the arm's chain would cost MuJoCo's ``xfrc_applied`` two dense Jacobians a step).
    ``omega`` (6,): the motors' state (rad/s). The vehicle's pose and twist come from ``qpos``/``qvel``
    (this step's); the arm elements' and the dofs' motions from ``xpos``/``xmat``/``cvel``/``cdof``
    (the last step's kinematics, as the disturbances use them)."""
    prm, R, tmp, d_free = ar.prm, ar.R_IB, ar.tmp, ar.d_free
    k = ar.noise_i[0]
    if k >= ar.normals.shape[0]:  # never in a twin (AeroPlant.before_run refills): reuse rather than overrun
        k = 0
    motor_noise_step(ar.noise_state, prm[P_NOISE_A], prm[P_NOISE_SIGMA], ar.normals[k])
    ar.noise_i[0] = k + 1
    for j in range(6):
        ar.omega[j] = omega[j]
        ar.omega_eff[j] = max(omega[j] * (1.0 + ar.noise_state[j]), 0.0)
    _quat_mat(qpos, q_free + 3, R)
    p_IB = qpos[q_free:q_free + 3]
    v_IB = qvel[d_free:d_free + 3]
    rotor_frames_I(p_IB, R, ar.p_BR, ar.z_BR, ar.p_IR, ar.z_IR)
    wp = ar.wp
    wb = ar.wind_body_I
    # no shear and no frozen field moving past: the same wind everywhere (exactly what wind_at gives)
    uniform = wp[WP_SHEAR] == 0.0 and (wp[WP_V] == 0.0 or (wp[WP_TURB] == 0.0 and ar.gusts.shape[0] == 0))
    # what follows the airspeed (the wind, inflow, ground and ceiling effect, H-forces, drag, the wake at the
    # arm) every P_AIR_PERIOD; what follows the rotor angle (blade pass, unbalance) and the speed noise every
    # step (sim/aero_plant.py AIR_PERIOD_S says why)
    refresh = t + 1e-9 >= prm[P_T_AIR]
    if refresh:
        prm[P_T_AIR] = t + prm[P_AIR_PERIOD]
        wind_at(t, p_IB, wp, ar.table, ar.gusts, wb)
        for j in range(6):
            if uniform:
                ar.wind_rotor[j, :] = wb
            else:
                wind_at(t, ar.p_IR[j], wp, ar.table, ar.gusts, ar.wind_rotor[j])
            # each inflow solve starts from the last one's inflow ratio v_i / (omega R), which follows the
            # speed noise far less than v_i does: the last v_i rescaled to this speed
            if ar.omega_air[j] > 0.0:
                ar.induced[j] *= ar.omega_eff[j] / ar.omega_air[j]
            ar.omega_air[j] = ar.omega_eff[j]
        rotor_air_step(ar.coef, ar.p_IR, ar.z_IR, ar.omega_eff, ar.spin, p_IB, v_IB, qvel[d_free + 3:d_free + 6], R,
                       ar.wind_rotor, wb, ar.d_below, ar.d_above, ar.thrust_factor_air, ar.induced, ar.wake_axis,
                       ar.wrench_air_I, ar.scratch)
    vibration_step(ar.coef, ar.p_IR, ar.z_IR, ar.omega_eff, ar.phi, p_IB, R, ar.thrust_factor_air, ar.wrench_air_I,
                   ar.thrust_factor, ar.wrench_I, ar.scratch, ar.disc_axes_B)
    for j in range(6):
        ctrl_rotor[j] = c_F * ar.omega_eff[j] * ar.omega_eff[j] * ar.thrust_factor[j]
    qfrc, cdof, dof_parent = ar.qfrc, ar.cdof, ar.dof_parent
    qfrc[:] = 0.0
    com = ar.subtree_com[vehicle]  # the robot is one tree under the vehicle's free joint
    w = ar.wrench_I
    add_wrench_qfrc(ar.vehicle_dof, dof_parent, cdof, com, xipos[vehicle], w[0], w[1], w[2], w[3], w[4], w[5], qfrc)
    for i in range(3):
        ar.airspeed_B[i] = (R[0, i] * (v_IB[0] - wb[0]) + R[1, i] * (v_IB[1] - wb[1]) + R[2, i] * (v_IB[2] - wb[2]))
    # arm segments and tool: cross-flow drag in wind plus the rotors' wake, at each element's centre (the wake
    # refreshed with the rest of the air, the drag on the element's velocity every step)
    coef = ar.coef
    rho, cd, radius = coef[C_RHO], prm[P_ARM_CD], coef[C_RADIUS]
    core, growth = coef[C_WAKE_CORE], coef[C_WAKE_GROWTH]
    p, ax, air, F = tmp[0], tmp[1], tmp[2], tmp[3]
    ar.arm_F_I[:] = 0.0
    for e in range(ar.el_body.shape[0]):
        b = ar.el_body[e]
        M = xmat[b]
        for i in range(3):
            p[i] = xpos[b, i] + M[3 * i] * ar.el_p[e, 0] + M[3 * i + 1] * ar.el_p[e, 1] + M[3 * i + 2] * ar.el_p[e, 2]
            ax[i] = M[3 * i] * ar.el_axis[e, 0] + M[3 * i + 1] * ar.el_axis[e, 1] + M[3 * i + 2] * ar.el_axis[e, 2]
        if uniform:
            air[:] = wb
        else:
            wind_at(t, p, wp, ar.table, ar.gusts, air)
        W = ar.el_wake[e]
        if refresh:
            wake_velocity_I(p, ar.p_IR, ar.z_IR, ar.wake_axis, ar.induced, radius, core, growth, W)
        cv = ar.cvel[b]  # [angular; linear] at the subtree centre of mass of the vehicle, in I
        r0, r1, r2 = p[0] - com[0], p[1] - com[1], p[2] - com[2]
        air[0] = cv[3] + cv[1] * r2 - cv[2] * r1 - air[0] - W[0]
        air[1] = cv[4] + cv[2] * r0 - cv[0] * r2 - air[1] - W[1]
        air[2] = cv[5] + cv[0] * r1 - cv[1] * r0 - air[2] - W[2]
        cylinder_drag_I(rho, cd, ar.el_diam[e], ar.el_len[e], air, ax, F)
        add_wrench_qfrc(ar.el_dof[e], dof_parent, cdof, com, p, F[0], F[1], F[2], 0.0, 0.0, 0.0, qfrc)
        for i in range(3):
            ar.arm_F_I[i] += F[i]
    rotor_phase_step(ar.phi, ar.omega_eff, ar.spin, dt)


@njit(**_JIT)
def _ray(m_ptr, d_ptr, p, u, surf, geom_xpos, geom_xmat, geom_size, normal):
    """Distance x along the ray p + x u (x >= 0) to the nearest surface geom it hits, inf if none: how far
    the rotor's wake (or inflow) runs before it meets the surface. Not the perpendicular distance x cos:
    a surface the ray grazes (a blade's face seen edge-on, a metre along the axis) would be at ~0 and
    give the full ground effect to a wake that only slides along it."""
    best = math.inf
    for k in range(surf.shape[0]):
        g, kind = surf[k, 0], surf[k, 1]
        if kind == _MESH:
            x = mj_rayMesh(m_ptr, d_ptr, g, p.ctypes.data, u.ctypes.data, normal.ctypes.data)
        else:
            x = mju_rayGeom(geom_xpos[g].ctypes.data, geom_xmat[g].ctypes.data, geom_size[g].ctypes.data,
                            p.ctypes.data, u.ctypes.data, kind, normal.ctypes.data)
        if 0.0 <= x < best:
            best = x
    return best


@njit(**_JIT)
def cast_rays(m_ptr, d_ptr, site_xpos, site_xmat, rotor_site, surf, geom_xpos, geom_xmat, geom_size, d_below, d_above,
              tmp):
    """Distances (m) from each rotor hub (site ``rotor_site[j]``) to the nearest surface along -z_R into
    ``d_below`` (6,) and along +z_R into ``d_above`` (6,); ``surf`` (k, 2) int32 rows (geom id, geom type)
    of the surface geoms; ``tmp`` (4, 3) scratch."""
    p, u, normal = tmp[0], tmp[1], tmp[2]
    for j in range(rotor_site.shape[0]):
        s = rotor_site[j]
        for i in range(3):
            p[i] = site_xpos[s, i]
            u[i] = -site_xmat[s, 3 * i + 2]
        d_below[j] = _ray(m_ptr, d_ptr, p, u, surf, geom_xpos, geom_xmat, geom_size, normal)
        for i in range(3):
            u[i] = -u[i]
        d_above[j] = _ray(m_ptr, d_ptr, p, u, surf, geom_xpos, geom_xmat, geom_size, normal)


@njit(inline="always", **_JIT)
def rays_if_due(t, ar, m_ptr, d_ptr, site_xpos):
    """At the start of a run of steps from ``t``: the ray casts, when ``RAY_PERIOD`` has passed."""
    prm = ar.prm
    if t + 1e-9 >= prm[P_T_RAY]:
        cast_rays(m_ptr, d_ptr, site_xpos, ar.site_xmat, ar.rotor_site, ar.surfaces, ar.geom_xpos, ar.geom_xmat,
                  ar.geom_size, ar.d_below, ar.d_above, ar.tmp)
        prm[P_T_RAY] = t + prm[P_RAY_PERIOD]
