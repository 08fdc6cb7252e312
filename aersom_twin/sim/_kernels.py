"""Compiled per-step arithmetic of the twin's plant (numba, nopython): the pneumatics (PWM valves,
chamber and layer pressures, bellows hysteresis), the stiffening layer's stiffness refresh, the
rotary servo, the rotor motors, the sensors' sampling, and ``twin_steps``, which runs several physics
steps with ``mj_step`` called from compiled code (MuJoCo's C library: ``_mjlib``) on one
``TwinArrays`` record; the external forces are ``_dist_kernel``'s, the air ``_aero_kernel``'s.

The plant and sensor classes (``sim/pneumatics.py``, ``sim/servo.py``, ``sim/jamming.py``,
``sim/sensors.py``) keep their state in small float arrays and call these functions, so one
implementation serves a single step and a run of steps. Python-float semantics are kept: the
same operations in the same order.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from aersom_twin.sim._aero_kernel import aero_blocks_at, aero_step_plant, aero_views, rays_if_due
from aersom_twin.sim._dist_kernel import apply_disturbances
from aersom_twin.sim._mjlib import mj_step as _mj_step
from aersom_twin.sim._views import (
    FLOAT,
    INT,
    b1c1_at,
    f8a2_at,
    f8c1_at,
    f8c2_at,
    f8c3_at,
    i8c1_at,
    int_at,
    pack,
)

_JIT = dict(cache=True, error_model="numpy")  # IEEE division (inf/nan), as numpy arrays give

SETTLED_KPA = 1e-6  # a chamber within this of its valve's target (1e-4 of the sensor's resolution) is there

# PneumaticsPlant scalar state and parameters (indices into its ``st`` / ``prm`` arrays)
ST_PHASE, ST_P_LAYER, ST_DT, ST_A_ON, ST_A_OFF, ST_A_LON, ST_A_LOFF, ST_HYST_VALID, ST_SIZE = range(9)
(PRM_PUMP, PRM_TE, PRM_TV, PRM_GAIN, PRM_LO, PRM_HI, PRM_PERIOD, PRM_TLE, PRM_TLV, PRM_LIN, PRM_QUAD, PRM_SCALE,
 PRM_SIZE) = range(13)
# ServoModel state and parameters
SV_QREF, SV_VREF, SV_INT, SV_SIZE = range(4)
SP_LIM, SP_VMAX, SP_AMAX, SP_KP, SP_KD, SP_KI, SP_GEAR, SP_NOLOAD, SP_STALL, SP_SIZE = range(10)
# twin_steps return codes
DONE, JAM_SWITCH = 0, 1
# twin_steps layer modes
LAYER_ABSENT, LAYER_NO_SLEEVE, LAYER_UNJAMMED, LAYER_JAMMED = range(4)


@njit(**_JIT)
def play_update(s, r, x):
    """Backlash operators in place: s (channels, n) <- min(max(s, x - r), x + r)."""
    for c in range(s.shape[0]):
        for i in range(s.shape[1]):
            v = s[c, i]
            lo = x[c] - r[i]
            if v < lo:
                v = lo
            hi = x[c] + r[i]
            if v > hi:
                v = hi
            s[c, i] = v


@njit(**_JIT)
def hysteresis_output(s, w, lin, quad, scale, x, out):
    """y = lin p - quad p^2 / scale + sum_i w_i s_i, clipped to <= 0; the weighted sum as even
    terms + odd terms (the order numpy's small matmul uses)."""
    n = s.shape[1]
    for c in range(s.shape[0]):
        ev = 0.0
        od = 0.0
        for i in range(n):
            v = s[c, i]
            if i == 0:
                ev = v * w[0]
            elif i == 1:
                od = v * w[1]
            elif i % 2 == 0:
                ev = ev + v * w[i]
            else:
                od = od + v * w[i]
        p = x[c]
        y = lin * p - quad * p * p / scale + (ev + od)
        out[c] = y if y < 0.0 else 0.0


@njit(**_JIT)
def valve_duty(prm, p_cmd, p_meas, duty):
    """Valve-driver PWM duty per chamber: steady-state feed-forward of the ON/OFF cycle plus a
    proportional correction on the sensed pressure."""
    pump, te, tv, gain, lo, hi = prm[PRM_PUMP], prm[PRM_TE], prm[PRM_TV], prm[PRM_GAIN], prm[PRM_LO], prm[PRM_HI]
    for i in range(duty.shape[0]):
        pc = min(max(p_cmd[i], lo), hi)
        frac = min(max(pc / pump, 0.0), 1.0)
        d = frac * te / (tv * (1.0 - frac) + frac * te + 1e-12) + gain * (p_meas[i] - pc)
        if pc >= -1e-9:  # zero command: vent fully
            d = 0.0
        if pc <= pump + 1e-9:
            d = 1.0
        duty[i] = min(max(d, 0.0), 1.0)


@njit(**_JIT)
def pneumatics_step(st, prm, p, on_until, von, duty, s, r, w, eff, p_cmd, p_meas, jam, dt):
    """Advance the pneumatics by dt (see ``PneumaticsPlant.step``); ``eff`` (3,) <- the effective
    pull pressures. Returns nothing; all state is in the arrays. ``st[ST_HYST_VALID]`` says the
    hysteresis has seen the current ``p`` (only this function changes ``p``; reset clears it)."""
    period = prm[PRM_PERIOD]
    if st[ST_PHASE] <= 1e-12:
        valve_duty(prm, p_cmd, p_meas, duty)
        for i in range(duty.shape[0]):
            on_until[i] = duty[i] * period - 1e-12
    ph = st[ST_PHASE]
    for i in range(von.shape[0]):
        von[i] = ph < on_until[i]
    st[ST_PHASE] = ph + dt
    if st[ST_PHASE] >= period - 1e-12:
        st[ST_PHASE] = 0.0
    if st[ST_DT] != dt:  # exact first-order decay factors for this step size
        st[ST_DT] = dt
        st[ST_A_ON] = math.exp(-dt / prm[PRM_TE])
        st[ST_A_OFF] = math.exp(-dt / prm[PRM_TV])
        st[ST_A_LON] = math.exp(-dt / prm[PRM_TLE])
        st[ST_A_LOFF] = math.exp(-dt / prm[PRM_TLV])
    pump, a_on, a_off, lo, hi = prm[PRM_PUMP], st[ST_A_ON], st[ST_A_OFF], prm[PRM_LO], prm[PRM_HI]
    same = st[ST_HYST_VALID] != 0.0
    for i in range(p.shape[0]):
        on = von[i]
        target = pump if on else 0.0
        q = target + (p[i] - target) * (a_on if on else a_off)
        if -SETTLED_KPA < q - target < SETTLED_KPA:  # arrived: the decay would only crawl in the last digits
            q = target
        q = min(max(q, lo), hi)
        if q != p[i]:
            same = False
        p[i] = q
    lt = pump if jam else 0.0
    st[ST_P_LAYER] = lt + (st[ST_P_LAYER] - lt) * (st[ST_A_LON] if jam else st[ST_A_LOFF])
    if same:
        # settled (vented or fully evacuated, valves steady): the play operators are idempotent
        # for a repeated input, so the hysteresis output is the last one, exactly
        return
    st[ST_HYST_VALID] = 1.0
    play_update(s, r, p)
    hysteresis_output(s, w, prm[PRM_LIN], prm[PRM_QUAD], prm[PRM_SCALE], p, eff)


@njit(**_JIT)
def layer_refresh(qv, rest_xy, k_xy, dk_xy, kf, qc, stiff_xy):
    """Secant stiffness of the x/y hinges (n, 2) from the deflection qv - rest_xy: hardening
    k (1 + (dq/qc)^2) for qc > 0, softening kf + (k - kf) / (1 + (dq/qc)^2) for qc < 0."""
    for k in range(qv.shape[0]):
        for j in range(2):
            t = (qv[k, j] - rest_xy[k, j]) / qc
            t = t * t
            t = t + 1.0
            if qc > 0:
                stiff_xy[k, j] = t * k_xy[j]
            else:
                stiff_xy[k, j] = dk_xy[j] / t + kf


@njit(**_JIT)
def servo_torque(sv, sp, target, q, qd, dt):
    """Dynamixel nested profile + position PID through the gear, limited by the torque-speed
    line (see ``ServoModel``); servo-side torque, N m."""
    lim = sp[SP_LIM]
    target = min(max(target, -lim), lim)
    # trapezoidal profile: accelerate at most amax, cruise at vmax, brake to stop on the target
    if not (target == sv[SV_QREF] and sv[SV_VREF] == 0.0):
        vmax, amax = sp[SP_VMAX], sp[SP_AMAX]
        e = target - sv[SV_QREF]
        v_stop = math.copysign(math.sqrt(2.0 * amax * abs(e)), e)
        v_des = min(max(v_stop, -vmax), vmax)
        dv = min(max(v_des - sv[SV_VREF], -amax * dt), amax * dt)
        sv[SV_VREF] += dv
        step = sv[SV_VREF] * dt
        if abs(step) >= abs(e) and abs(sv[SV_VREF]) <= amax * dt * 2:
            sv[SV_QREF] = target
            sv[SV_VREF] = 0.0
        else:
            sv[SV_QREF] += step
    else:
        sv[SV_VREF] = 0.0
    e = sv[SV_QREF] - q
    sv[SV_INT] = min(max(sv[SV_INT] + e * dt, -0.05), 0.05)
    tau_joint = sp[SP_KP] * e + sp[SP_KD] * (sv[SV_VREF] - qd) + sp[SP_KI] * sv[SV_INT]
    tau_servo = tau_joint / sp[SP_GEAR]
    w_servo = qd * sp[SP_GEAR]
    frac = 1.0 - abs(w_servo) / sp[SP_NOLOAD]
    stall = sp[SP_STALL]
    limit = stall * max(frac, 0.0) if tau_servo * w_servo > 0 else stall  # driving along the motion / braking
    return min(max(tau_servo, -limit), limit)


@njit(**_JIT)
def gear_friction(qd, friction_Nm, regularization_rad_s):
    """Joint-side Coulomb friction opposing the speed, linear below ``regularization_rad_s``."""
    s = qd / regularization_rad_s
    return -friction_Nm * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)


# motion-capture sampler state of a Twin (int64 ``mc_i``: samples taken, noise rows used; float
# ``mc_f``: next sample time, period, position / attitude / tip noise sigma, noise on)
MI_COUNT, MI_NOISE, MI_PULLED, MI_SIZE = range(4)
MF_NEXT, MF_PERIOD, MF_SIG_P, MF_SIG_A, MF_SIG_TIP, MF_NOISE_ON, MF_SIZE = range(7)


@njit(**_JIT)
def _mat3_mul(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(**_JIT)
def quat_to_matrix(w, x, y, z, out):
    """Rotation matrix (3, 3) into ``out`` of the quaternion (w, x, y, z), normalised here; NaN
    for a zero or non-finite one."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (n >= 1e-12 and math.isfinite(n)):
        n = math.nan
    w, x, y, z = w / n, x / n, y / n, z / n
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@njit(**_JIT)
def _rot_into(axis, angle, out):
    """Elementary rotation about x (0), y (1) or z (2) into ``out`` (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    out[:, :] = 0.0
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[axis, axis] = 1.0
    out[i, i], out[i, j], out[j, i], out[j, j] = c, -s, s, c


@njit(**_JIT)
def mocap_sample(t, qpos, q_free, site_xpos, xpos, xmat, site_tip, base, mc_i, mc_f, ring_t, ring_p, ring_R, ring_tip,
                 noise, tip_noise, tmp):
    """One OptiTrack sample into the ring (index = samples taken mod capacity): the vehicle's
    position and attitude (free joint; a broken attitude reads as NaN, which the flight
    controller rejects by name) and the arm tip in S0, with noise from the pre-drawn standard
    normals (rows of ``noise``: 3 position, 3 attitude; ``tip_noise``: 3) when on; the attitude
    noise as R Rz(a_z) Ry(a_y) Rx(a_x). ``tmp`` (3, 3, 3) scratch: nothing is allocated."""
    i = mc_i[MI_COUNT] % ring_t.shape[0]
    mc_i[MI_COUNT] += 1
    ring_t[i] = t
    R = ring_R[i]
    quat_to_matrix(qpos[q_free + 3], qpos[q_free + 4], qpos[q_free + 5], qpos[q_free + 6], R)
    d0, d1, d2 = (
        site_xpos[site_tip, 0] - xpos[base, 0],
        site_xpos[site_tip, 1] - xpos[base, 1],
        site_xpos[site_tip, 2] - xpos[base, 2],
    )
    R0 = xmat[base]
    tip0 = R0[0] * d0 + R0[3] * d1 + R0[6] * d2  # R_I,S0^T (p_tip - p_S0)
    tip1 = R0[1] * d0 + R0[4] * d1 + R0[7] * d2
    tip2 = R0[2] * d0 + R0[5] * d1 + R0[8] * d2
    p0, p1, p2 = qpos[q_free], qpos[q_free + 1], qpos[q_free + 2]
    if mc_f[MF_NOISE_ON] != 0.0:
        k = mc_i[MI_NOISE]
        mc_i[MI_NOISE] += 1
        sp, sa, st = mc_f[MF_SIG_P], mc_f[MF_SIG_A], mc_f[MF_SIG_TIP]
        p0, p1, p2 = p0 + sp * noise[k, 0], p1 + sp * noise[k, 1], p2 + sp * noise[k, 2]
        E, T = tmp[0], tmp[1]
        for axis, col in ((2, 5), (1, 4), (0, 3)):  # R <- R Rz, then Ry, then Rx
            _rot_into(axis, sa * noise[k, col], E)
            _mat3_mul(R, E, T)
            R[:, :] = T
        tip0, tip1, tip2 = tip0 + st * tip_noise[k, 0], tip1 + st * tip_noise[k, 1], tip2 + st * tip_noise[k, 2]
    ring_p[i, 0], ring_p[i, 1], ring_p[i, 2] = p0, p1, p2
    ring_tip[i, 0], ring_tip[i, 1], ring_tip[i, 2] = tip0, tip1, tip2


# pressure sensors of a Twin (float ``pr_f``: next sample time, period, noise sigma, sensor range
# low / high, noise on; int64 ``pr_i``: noise rows used)
PF_NEXT, PF_PERIOD, PF_SIGMA, PF_LO, PF_HI, PF_NOISE_ON, PF_SIZE = range(7)


@njit(**_JIT)
def pressure_sample(p, meas, pr_i, pr_f, noise):
    """ZSE30A readings (3,) of the chamber pressures ``p`` into ``meas``: noise from the next
    pre-drawn standard-normal row, clipped to the sensor range, 0.1 kPa display resolution
    (``np.round(x, 1)`` = rint(10 x) / 10); exact pressures without noise."""
    if pr_f[PF_NOISE_ON] == 0.0:
        for i in range(p.shape[0]):
            meas[i] = p[i]
        return
    k = pr_i[0]
    pr_i[0] += 1
    for i in range(p.shape[0]):
        x = min(max(p[i] + pr_f[PF_SIGMA] * noise[k, i], pr_f[PF_LO]), pr_f[PF_HI])
        meas[i] = np.rint(x * 10.0) / 10.0


class TwinArrays(NamedTuple):
    """What ``twin_steps`` works on that is fixed for a Twin: scalars and the arrays of its plant
    models, sensors and MjData (every owner updates its arrays in place, so the record is built
    once, when the twin binds its loop). Grouped by owner. Passed by address (``twin_tables``, and
    ``twin_views`` inside the loop): as a tuple, numba would unbox its 45 arrays on every call (~11 us)."""

    dt: float  # physics step, s
    m_ptr: int  # mjModel* / mjData* of the twin, as integers
    d_ptr: int
    # pneumatics (PneumaticsPlant and its BellowsHysteresis)
    pn_st: np.ndarray
    pn_prm: np.ndarray
    p_chamber: np.ndarray
    on_until: np.ndarray
    valve_on: np.ndarray
    duty: np.ndarray
    play_s: np.ndarray
    play_r: np.ndarray
    play_w: np.ndarray
    p_effective: np.ndarray
    p_meas: np.ndarray  # the pressure sensors' last readings (the valve driver's feedback)
    # stiffening layer (jamming.LayerArrays) and chamber forces
    jam_on_kpa: float
    jam_off_kpa: float
    q_xy: np.ndarray
    rest_xy: np.ndarray
    k_xy: np.ndarray
    dk_xy: np.ndarray
    stiff_xy: np.ndarray
    ctrl_chamber: np.ndarray
    force_per_kpa: float
    # rotors
    omega: np.ndarray
    w_cmd: np.ndarray
    motor_a: float  # exp(-dt / motor time constant)
    ctrl_rotor: np.ndarray
    c_F: float
    # rotary servo and gear friction
    sv: np.ndarray
    sp: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    q_rot: int
    d_rot: int
    ctrl: np.ndarray
    act_servo: int
    act_friction: int
    friction_Nm: float
    friction_reg: float
    # external forces (apply_disturbances)
    dist_state: np.ndarray
    tip_F: np.ndarray
    tip_site: int
    tip_body: int
    vehicle: int
    xfrc: np.ndarray
    xpos: np.ndarray
    xmat: np.ndarray
    xipos: np.ndarray
    site_xpos: np.ndarray
    ext_wrench_B: np.ndarray
    # motion capture (mocap_sample)
    q_free: int
    base: int
    mc_i: np.ndarray
    mc_f: np.ndarray
    ring_t: np.ndarray
    ring_p: np.ndarray
    ring_R: np.ndarray
    ring_tip: np.ndarray
    mc_noise: np.ndarray
    mc_tip_noise: np.ndarray
    mc_tmp: np.ndarray
    # pressure sensors (pressure_sample)
    pr_i: np.ndarray
    pr_f: np.ndarray
    pr_noise: np.ndarray

# each field's kind for ``_views.pack`` (by name; the order is TwinArrays')
TWIN_KINDS = dict(
    dt=FLOAT, m_ptr=INT, d_ptr=INT, pn_st='f8c1', pn_prm='f8c1', p_chamber='f8c1', on_until='f8c1', valve_on='b1c1',
    duty='f8c1', play_s='f8c2', play_r='f8c1', play_w='f8c1', p_effective='f8c1', p_meas='f8c1', jam_on_kpa=FLOAT,
    jam_off_kpa=FLOAT, q_xy='f8a2', rest_xy='f8c2', k_xy='f8c1', dk_xy='f8c1', stiff_xy='f8a2', ctrl_chamber='f8c1',
    force_per_kpa=FLOAT, omega='f8c1', w_cmd='f8c1', motor_a=FLOAT, ctrl_rotor='f8c1', c_F=FLOAT, sv='f8c1',
    sp='f8c1', qpos='f8c1', qvel='f8c1', q_rot=INT, d_rot=INT, ctrl='f8c1', act_servo=INT, act_friction=INT,
    friction_Nm=FLOAT, friction_reg=FLOAT, dist_state='f8c1', tip_F='f8c1', tip_site=INT, tip_body=INT, vehicle=INT,
    xfrc='f8c2', xpos='f8c2', xmat='f8c2', xipos='f8c2', site_xpos='f8c2', ext_wrench_B='f8c1', q_free=INT,
    base=INT, mc_i='i8c1', mc_f='f8c1', ring_t='f8c1', ring_p='f8c2', ring_R='f8c3', ring_tip='f8c2',
    mc_noise='f8c2', mc_tip_noise='f8c2', mc_tmp='f8c3', pr_i='i8c1', pr_f='f8c1', pr_noise='f8c2',
)
assert tuple(TWIN_KINDS) == TwinArrays._fields


def twin_tables(record: TwinArrays) -> tuple[np.ndarray, np.ndarray, tuple]:
    """(table, floats, the arrays kept) of ``record`` for ``twin_steps`` (``_views.pack``)."""
    return pack(tuple(record), tuple(TWIN_KINDS.values()))


@njit(inline="always", **_JIT)
def twin_views(t, f):
    """The ``TwinArrays`` of ``twin_tables``' (table, floats): views of the same memory (positions as
    TWIN_KINDS orders them: tests/test_sim_views.py checks every field against the record)."""
    return TwinArrays(
        f[0], int_at(t, 1), int_at(t, 2), f8c1_at(t, 3), f8c1_at(t, 4), f8c1_at(t, 5), f8c1_at(t, 6), b1c1_at(t, 7),
        f8c1_at(t, 8), f8c2_at(t, 9), f8c1_at(t, 10), f8c1_at(t, 11), f8c1_at(t, 12), f8c1_at(t, 13), f[14], f[15],
        f8a2_at(t, 16), f8c2_at(t, 17), f8c1_at(t, 18), f8c1_at(t, 19), f8a2_at(t, 20), f8c1_at(t, 21), f[22],
        f8c1_at(t, 23), f8c1_at(t, 24), f[25], f8c1_at(t, 26), f[27], f8c1_at(t, 28), f8c1_at(t, 29), f8c1_at(t, 30),
        f8c1_at(t, 31), int_at(t, 32), int_at(t, 33), f8c1_at(t, 34), int_at(t, 35), int_at(t, 36), f[37], f[38],
        f8c1_at(t, 39), f8c1_at(t, 40), int_at(t, 41), int_at(t, 42), int_at(t, 43), f8c2_at(t, 44), f8c2_at(t, 45),
        f8c2_at(t, 46), f8c2_at(t, 47), f8c2_at(t, 48), f8c1_at(t, 49), int_at(t, 50), int_at(t, 51), i8c1_at(t, 52),
        f8c1_at(t, 53), f8c1_at(t, 54), f8c2_at(t, 55), f8c3_at(t, 56), f8c2_at(t, 57), f8c2_at(t, 58), f8c2_at(t, 59),
        f8c3_at(t, 60), i8c1_at(t, 61), f8c1_at(t, 62), f8c2_at(t, 63),
    )


@njit(nogil=True, **_JIT)  # no Python objects inside: other threads (the dashboard's server) run meanwhile
def twin_steps(n, t, skip_pneumatics_first, t_next_flight, t_next_arm, p_cmd, jam, layer_mode, kf, qc, eta_target,
               dist_table, twin_table, twin_floats, aero_table):
    """Up to ``n`` physics steps (plant, external forces, ``mj_step``, motion-capture samples)
    from time ``t`` on the twin's ``TwinArrays`` (``twin_tables``' table and floats); stops early
    before a step at which a controller is due, when the mocap ring or a sensor's noise rows need Python, or (code
    JAM_SWITCH) when the layer pressure crosses a jam threshold, after that step's pneumatics
    (Python switches the layer, then calls again with ``skip_pneumatics_first``). ``aero_table``: the
    ``AeroBlocks``' (``_aero_kernel.aero_tables``), the rotors' thrust and the aerodynamic forces from
    ``_aero_kernel.aero_step_plant`` on them; None in vacuum, c_F omega^2 (numba compiles the loop once for
    each, the vacuum one without the air's code). Returns (steps completed, time, code)."""
    a = twin_views(twin_table, twin_floats)
    if aero_table is not None:
        ae = aero_views(aero_blocks_at(aero_table))
        rays_if_due(t, ae, a.m_ptr, a.d_ptr, a.site_xpos)
    dt, pst, pr_f, pr_noise, mc_f = a.dt, a.pn_st, a.pr_f, a.pr_noise, a.mc_f
    omega, w_cmd, qpos, qvel, ctrl = a.omega, a.w_cmd, a.qpos, a.qvel, a.ctrl
    k = 0
    while k < n:
        if k > 0 and (t + 1e-9 >= t_next_flight or t + 1e-9 >= t_next_arm):
            break
        if not (k == 0 and skip_pneumatics_first):
            # pressure sensors at the PWM rate (the valve driver's feedback and the arm's reading)
            if t + 1e-9 >= pr_f[PF_NEXT]:
                if pr_f[PF_NOISE_ON] != 0.0 and a.pr_i[0] >= pr_noise.shape[0]:
                    break  # Python draws the next noise rows (k > 0 here: it refills before each call)
                pressure_sample(a.p_chamber, a.p_meas, a.pr_i, pr_f, pr_noise)
                pr_f[PF_NEXT] += pr_f[PF_PERIOD]
            pneumatics_step(pst, a.pn_prm, a.p_chamber, a.on_until, a.valve_on, a.duty, a.play_s, a.play_r, a.play_w,
                            a.p_effective, p_cmd, a.p_meas, jam, dt)
            if layer_mode == LAYER_UNJAMMED and pst[ST_P_LAYER] <= a.jam_on_kpa:
                return k, t, JAM_SWITCH
            if layer_mode == LAYER_JAMMED and pst[ST_P_LAYER] >= a.jam_off_kpa:
                return k, t, JAM_SWITCH
        if layer_mode != LAYER_ABSENT:
            if math.isfinite(qc):
                layer_refresh(a.q_xy, a.rest_xy, a.k_xy, a.dk_xy, kf, qc, a.stiff_xy)
            for i in range(a.ctrl_chamber.shape[0]):
                a.ctrl_chamber[i] = a.p_effective[i] * a.force_per_kpa
        # first-order motor lag toward the (clipped) command
        for j in range(omega.shape[0]):
            omega[j] = (omega[j] - w_cmd[j]) * a.motor_a + w_cmd[j]
        qd = qvel[a.d_rot]
        ctrl[a.act_servo] = servo_torque(a.sv, a.sp, eta_target, qpos[a.q_rot], qd, dt)
        ctrl[a.act_friction] = gear_friction(qd, a.friction_Nm, a.friction_reg)
        if aero_table is None:
            for j in range(omega.shape[0]):
                a.ctrl_rotor[j] = omega[j] * omega[j] * a.c_F
        if a.dist_state[0] != 0.0 or a.dist_state[1] != 0.0 or dist_table.shape[0] > 0:
            apply_disturbances(t, dist_table, a.dist_state, a.tip_F, a.tip_site, a.tip_body, a.vehicle, a.xfrc, a.xpos,
                               a.xmat, a.xipos, a.site_xpos, a.ext_wrench_B)
        if aero_table is not None:
            aero_step_plant(t, dt, ae, omega, a.ctrl_rotor, a.c_F, qpos, qvel, a.q_free, a.vehicle, a.xpos, a.xmat,
                            a.xipos)
        _mj_step(a.m_ptr, a.d_ptr)
        t = t + dt  # what mj_step did to d.time
        k += 1
        if t + 1e-9 >= mc_f[MF_NEXT]:  # the step after which a mocap sample is due
            mc_f[MF_NEXT] += mc_f[MF_PERIOD]
            mocap_sample(t, qpos, a.q_free, a.site_xpos, a.xpos, a.xmat, a.tip_site, a.base, a.mc_i, mc_f, a.ring_t,
                         a.ring_p, a.ring_R, a.ring_tip, a.mc_noise, a.mc_tip_noise, a.mc_tmp)
            # hand back before the ring could overwrite unread samples or the noise runs out
            if a.mc_i[MI_COUNT] - a.mc_i[MI_PULLED] >= a.ring_t.shape[0] or a.mc_i[MI_NOISE] >= a.mc_noise.shape[0]:
                break
    return k, t, DONE



def _stamp_dependencies(dispatcher, files) -> None:
    """Numba's cache checks only the caller's own source file, yet ``twin_steps`` carries the compiled
    code of what it calls in other modules: fold those ``files`` into its cache stamp, so an edit there
    recompiles it instead of loading a stale loop (a numba without these internals just skips this)."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is None or not hasattr(cache_file, "_source_stamp"):
        return
    h = hashlib.sha256()
    for f in files:
        h.update(f.read_bytes())
    cache_file._source_stamp = (cache_file._source_stamp, h.hexdigest())


_HERE = Path(__file__).resolve().parent
_stamp_dependencies(twin_steps, sorted((_HERE.parent / "aero").glob("*.py"))
                    + [_HERE / f"{name}.py" for name in ("_aero_kernel", "_dist_kernel", "_mjlib", "_views")])
