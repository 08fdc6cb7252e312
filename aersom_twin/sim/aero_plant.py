"""The twin's air: the seeded wind field, motor-speed noise and rotor angles, the rotors' view of
nearby surfaces (ray casts for ground and ceiling effect) and the arm's drag elements, held as the
``_aero_kernel.AeroArrays`` record (by name) over the ``AeroBlocks`` the compiled step loop takes
(aersom_twin/aero/ has the force laws; its package docstring says how a plant integrates them, and this
module is that plant side).

Before each run of compiled steps (``before_run``; a run lasts at most ``RUN_HORIZON_S``, in flight one
5 ms controller period): the wind's clock and turbulence buffer advanced, fresh normal draws for the
speed noise. At the start of a run, once ``RAY_PERIOD_S`` (50 Hz) has passed, two ray casts per rotor
(compiled: ``_aero_kernel.rays_if_due``) from its hub along -z_R and +z_R against the scene's surfaces
only (``mju_rayGeom`` / ``mj_rayMesh`` per surface geom: the robot's own geoms, and objects thinner
than a rotor radius, a cable, give no ground effect); the distance handed to the kernel is the one along
the axis to the surface hit (aersom_twin/aero/proximity.py says why not the perpendicular one). In
the steps, what follows the airspeed is refreshed every ``AIR_PERIOD_S`` and what follows the rotor
angles every step (see there). ``telemetry()`` gives the last step's values for the ``/wind`` channel.

Randomness: the ``SeedSequence`` given to ``reset`` (the twin's fifth stream), split into the wind's
turbulence and the rotors' vibration (initial rotor angles, speed-noise states and draws).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from aersom_twin.aero import (
    WindField,
    aero_coefficients,
    disc_reference_axes,
    initial_motor_noise,
    initial_rotor_phases,
    motor_noise_coefficients,
)
from aersom_twin.aero.wind import WP_MX, WP_MZ, WP_TURB, GustConfig, WindConfig
from aersom_twin.params import RobotParams
from aersom_twin.sim._aero_kernel import (
    P_AIR_PERIOD,
    P_ARM_CD,
    P_NOISE_A,
    P_NOISE_SIGMA,
    P_RAY_PERIOD,
    P_SIZE,
    P_T_AIR,
    P_T_RAY,
    AeroBlocks,
    aero_arrays_of,
    aero_blocks,
    aero_tables,
)
from aersom_twin.sim.addresses import ModelAddresses, is_descendant
from aersom_twin.sim.config import TwinConfig
from aersom_twin.sim.model import EE_LENGTH_M
from aersom_twin.vehicle import rotor_geometry

RAY_PERIOD_S = 0.02  # ground / ceiling distances refreshed at 50 Hz (the vehicle moves < 2 cm in that time)
# What follows the airspeed is refreshed at 200 Hz and held between: the wind, each rotor's inflow, ground and
# ceiling effect, H-force and rolling moment, the airframe drag, and the rotors' wake at the arm's elements.
# What follows the rotor angle (blade pass at ~140 Hz, unbalance at ~70 Hz in hover), the motors' speed
# noise and the drag on the arm elements' velocity are computed every step. The held quantities follow the
# vehicle's airspeed (it changes by < 1 cm/s in 5 ms in hover, flight and a 5 m/s wind), the speed noise
# (tau 40 ms) and the arm's swing; the wake itself takes ~40 ms to run from the discs to the arm (0.3 m at
# ~7 m/s), a delay the model leaves out.
AIR_PERIOD_S = 0.005
RUN_HORIZON_S = 0.1  # the longest compiled run of steps (the wind and the draws are prepared that far)
NORMAL_ROWS = 1024  # speed-noise draws held ahead (rows of 6)
ARM_DRAG_STATIONS = 2  # drag elements along the soft arm
# assumed: cross-flow width of each tool (the widest part of its geoms in sim/model.py)
TOOL_WIDTH_M = {"gripper": 0.07, "camera": 0.04, "bolt": 0.034, "none": 0.0}


class AeroTelemetry(NamedTuple):
    """The last physics step's air (fresh arrays): wind at the vehicle (3,) m/s in I; the vehicle's
    airspeed (3,) m/s in B; thrust factors (6,) (thrust / (c_F omega_eff^2)); induced velocities (6,)
    m/s; ``wrench_I`` (6,) [N; N m] the aerodynamic wrench on the vehicle about its centre of mass, in I:
    what acts beyond the vacuum rotor model c_F omega^2 (omega the motors' state), i.e. airframe drag,
    rotor H-forces, rolling moments, unbalance, and the rotors' thrust and reaction torque beyond
    c_F omega^2 (inflow, ground / ceiling effect, blade pass, speed noise); ``arm_force_I`` (3,) N the
    drag on the arm and the tool."""

    wind_I: np.ndarray
    airspeed_B: np.ndarray
    thrust_factor: np.ndarray
    induced_m_s: np.ndarray
    wrench_I: np.ndarray
    arm_force_I: np.ndarray


def drag_elements(model: mujoco.MjModel, robot: RobotParams, end_effector: str) -> tuple[np.ndarray, ...]:
    """(body (n,) int64, centre (n, 3) and unit axis (n, 3) in the body frame,
    length (n,), diameter (n,)) of the cylinders the arm's drag acts on: the soft arm in
    ``ARM_DRAG_STATIONS`` pieces of equal length, each on the segment body its centre lies in (along
    that body's z; the chain as sim/model.py lays it out: a half-pitch stub on arm_base, segments of one
    pitch, a half-pitch last one), or the rigid arm whole; and the tool on ee_mount. The force of each
    acts on that body at the element's centre."""
    ap = robot.soft_arm
    rows = []
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "arm_rigid") >= 0:
        rows.append(("arm_rigid", ap.length_m / 2, ap.length_m, ap.diameter_m))
    else:
        n = ap.n_holders
        pitch = ap.length_m / n
        starts = [0.0] + [pitch / 2 + k * pitch for k in range(n)]  # arc length of each body's origin
        names = ["arm_base"] + [f"arm_seg{k}" for k in range(n)]
        piece = ap.length_m / ARM_DRAG_STATIONS
        for i in range(ARM_DRAG_STATIONS):
            s_c = (i + 0.5) * piece
            b = max(k for k in range(len(starts)) if starts[k] <= s_c)
            rows.append((names[b], s_c - starts[b], piece, ap.diameter_m))
    L_ee = EE_LENGTH_M[end_effector]
    if L_ee > 0:
        rows.append(("ee_mount", L_ee / 2, L_ee, TOOL_WIDTH_M[end_effector]))
    body = np.array([model.body(name).id for name, *_ in rows], np.int64)
    centre = np.array([[0.0, 0.0, z] for _, z, _, _ in rows])
    axis = np.tile([0.0, 0.0, 1.0], (len(rows), 1))
    return (body, centre, axis, np.array([r[2] for r in rows]),
            np.array([r[3] for r in rows]))


def last_dof(model: mujoco.MjModel, body: int) -> int:
    """The last dof of the chain that moves ``body`` (its own, else its nearest moving ancestor's; -1: none),
    where ``_aero_kernel.add_wrench_qfrc`` starts its walk down ``dof_parentid``."""
    b = body
    while b > 0 and model.body_dofnum[b] == 0:
        b = int(model.body_parentid[b])
    return int(model.body_dofadr[b] + model.body_dofnum[b] - 1) if b > 0 else -1


def surface_geoms(model: mujoco.MjModel, vehicle: int, radius_m: float) -> np.ndarray:
    """(ngeom,) bool: geoms a rotor's wake or inflow sees as a surface: not the robot's, and a plane or
    at least a rotor radius across in two directions (its bounding box)."""
    out = np.zeros(model.ngeom, bool)
    for g in range(model.ngeom):
        if is_descendant(model, int(model.geom_bodyid[g]), vehicle):
            continue
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            out[g] = True
        else:
            out[g] = float(np.sort(2.0 * model.geom_aabb[g, 3:])[1]) >= radius_m
    return out


class AeroPlant:
    """The air of one twin. ``enabled`` False: the twin flies in vacuum (the kernel never reads the
    arrays). ``table``: the ``AeroBlocks``' address table for ``twin_steps`` (rebuilt by ``reset``,
    ``set_wind`` and ``add_gust``; the blocks are kept with it)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, addr: ModelAddresses, config: TwinConfig,
                 dt: float) -> None:
        """``config``: the twin's, resolved (its ``robot``, ``wind``, ``aerodynamics`` and tool)."""
        self.model, self.data, self.addr, self.robot = model, data, addr, config.robot
        robot = config.robot
        self.wind_config, self._enabled, self.dt = config.wind, bool(config.aerodynamics), float(dt)
        self.wind_ramp_s = float(config.wind_ramp_s)
        end_effector = config.model.end_effector
        g = rotor_geometry(robot.vehicle)
        self._geom = (np.ascontiguousarray(g.p_BR), np.ascontiguousarray(g.z_B), np.asarray(g.spin, float))
        self._disc_axes_B = np.zeros((2, 6, 3))
        for j in range(6):
            disc_reference_axes(self._geom[1][j], np.eye(3)[0], np.eye(3)[1], self._disc_axes_B[0, j],
                                self._disc_axes_B[1, j])
        self._coef = aero_coefficients(robot)
        vp = robot.vehicle
        self._cF, self._kappa = vp.thrust_coeff_N_s2, vp.torque_coeff_Nm_s2 / vp.thrust_coeff_N_s2
        self._elements = drag_elements(model, robot, end_effector)
        self._rotor_site = np.array([model.site(f"rotor{j + 1}").id for j in range(6)], np.int64)
        self._el_dof = np.array([last_dof(model, int(b)) for b in self._elements[0]], np.int64)
        self._need = math.ceil(RUN_HORIZON_S / self.dt) + 2  # steps one compiled run may take
        self._rows = max(NORMAL_ROWS, 4 * self._need)
        surf = np.flatnonzero(surface_geoms(model, addr.vehicle, robot.aero.rotor_radius_m))
        self._surfaces = np.array([(g, model.geom_type[g]) for g in surf], np.int32).reshape(-1, 2)
        self.table: np.ndarray | None = None
        self._kept: tuple = ()

    def reset(self, seq: np.random.SeedSequence) -> None:
        """Wind, rotor angles and speed noise from ``seq``; the ray casts run before the next step."""
        wind_seq, vib_seq = seq.spawn(2)
        self._wind_seq = wind_seq  # a wind set at run time draws its turbulence from the next child of this
        self._rng = rng = np.random.default_rng(vib_seq)
        self.wind = WindField(self.wind_config, np.random.default_rng(wind_seq), lookahead_s=1.0)
        self._turbulent = self.wind.kernel_arrays()[0][WP_TURB] != 0.0
        a, sigma = motor_noise_coefficients(self.dt, self.robot)
        prm = np.zeros(P_SIZE)
        prm[P_NOISE_A], prm[P_NOISE_SIGMA], prm[P_ARM_CD] = a, sigma, self.robot.aero.arm_drag_coeff
        prm[P_T_RAY], prm[P_RAY_PERIOD] = -math.inf, RAY_PERIOD_S  # the first run of steps casts the rays
        prm[P_T_AIR], prm[P_AIR_PERIOD] = -math.inf, AIR_PERIOD_S  # the first step computes the air
        phi = initial_rotor_phases(rng)
        noise = initial_motor_noise(rng, self.robot)
        m, d = self.model, self.data
        body, centre, axis, length, diam = self._elements
        p_BR, z_BR, spin = self._geom
        self._ramping = True
        wp, table, gusts = self.wind.kernel_arrays()
        self._use(aero_blocks(self.addr.d_free, self._coef, prm, wp, table, gusts, self._rows, self._rotor_site,
                              self._surfaces, d.site_xmat, d.geom_xpos, d.geom_xmat, m.geom_size, d.cvel,
                              d.subtree_com, d.cdof, d.qfrc_applied, m.dof_parentid.astype(np.int64),
                              last_dof(m, self.addr.vehicle), len(body)))
        tel = self._tel  # views into the blocks: filled in place
        rng.standard_normal(out=tel.normals)  # the speed-noise draws ahead (before_run refills them)
        tel.p_BR[:], tel.z_BR[:], tel.spin[:], tel.phi[:], tel.noise_state[:] = p_BR, z_BR, spin, phi, noise
        tel.disc_axes_B[:] = self._disc_axes_B
        tel.d_below[:], tel.d_above[:], tel.thrust_factor[:], tel.thrust_factor_air[:] = math.inf, math.inf, 1.0, 1.0
        tel.el_body[:], tel.el_dof[:], tel.el_p[:], tel.el_axis[:] = body, self._el_dof, centre, axis
        tel.el_len[:], tel.el_diam[:] = length, diam

    @property
    def enabled(self) -> bool:
        """The twin flies in air (False: vacuum, and the air's generalized forces are gone)."""
        return self._enabled

    @enabled.setter
    def enabled(self, on: bool) -> None:
        self._enabled = bool(on)
        if not on:  # the compiled loop in vacuum leaves qfrc_applied alone: the air's last forces would stay
            self.data.qfrc_applied[:] = 0.0

    def set_wind(self, config: WindConfig, t_s: float) -> None:
        """Replace the wind from ``t_s`` (the twin's time) on: a new field of ``config`` (its gusts' ``at_s``
        are twin times) whose turbulence comes from the next child of the reset's wind stream, so the same
        seed and the same changes at the same times give the same air. No ramp: the new mean is there at
        once. The caller holds whatever serialises it with stepping (the dashboard's control lock)."""
        self.wind_config = config
        self.wind = WindField(config, np.random.default_rng(self._wind_seq.spawn(1)[0]), t0_s=t_s, lookahead_s=1.0)
        self._turbulent = self.wind.kernel_arrays()[0][WP_TURB] != 0.0
        self._ramping = False
        wp, table, gusts = self.wind.kernel_arrays()
        self._use(self._blocks._replace(wp=wp, table=table, gusts=gusts))

    def add_gust(self, gust: GustConfig) -> None:
        """Add a gust (``at_s`` a twin time) to the wind as it is, turbulence unchanged."""
        self.wind.add_gust(gust)
        self.wind_config = self.wind.config
        self._use(self._blocks._replace(gusts=self.wind.kernel_arrays()[2]))

    def _use(self, blocks: AeroBlocks) -> None:
        """``blocks`` for the kernel (``table``) and, named, for the telemetry (``_tel``: views of them)."""
        # the arrays the table points at stay alive with it, and the last table's one change longer (a caller
        # that changes the wind while a compiled run still reads the old table: see Twin.set_wind)
        self._kept_before = self._kept
        self._blocks, self._tel = blocks, aero_arrays_of(blocks)
        self.table, self._kept = aero_tables(blocks)
        self._tel.prm[P_T_AIR] = -math.inf  # a wind set or a gust added is felt from the next step on

    def before_run(self, t_s: float) -> float:
        """Make the arrays valid for a compiled run of steps from ``t_s``; returns the time the run must
        stop by. (The run casts the rays at its start when due: they never stop one, since in flight the
        runs end at the controller's ticks anyway, and an extra stop costs a pass through Python.)"""
        w = self.wind
        if self._turbulent and t_s > w.t_s:  # else the field is fixed: the kernel's clock is all it needs
            w.step(t_s - w.t_s)
            w.prepare(t_s + RUN_HORIZON_S + 2.0 * self.dt)
        if self.wind_ramp_s > 0.0 and self._ramping:  # the mean wind rises from calm, a step per run of steps
            f = min(t_s / self.wind_ramp_s, 1.0)
            self._tel.wp[WP_MX:WP_MZ + 1] = [f * x for x in self.wind_config.mean_m_s]
            self._ramping = f < 1.0
        normals, noise_i = self._tel.normals, self._tel.noise_i
        used = int(noise_i[0])
        if used > self._rows - self._need:  # keep the draws in the stream's order
            left = self._rows - used
            normals[:left] = normals[used:]
            self._rng.standard_normal(out=normals[left:])
            noise_i[0] = 0
        return t_s + RUN_HORIZON_S

    def telemetry(self) -> AeroTelemetry:
        ar = self._tel
        if not self.enabled:  # vacuum: no wind, no aerodynamic force; the airspeed is the velocity
            v = self.data.qvel[self.addr.d_free:self.addr.d_free + 3]
            v_B = self.data.xmat[self.addr.vehicle].reshape(3, 3).T @ v
            return AeroTelemetry(np.zeros(3), v_B, np.ones(6), np.zeros(6), np.zeros(6), np.zeros(3))
        w = ar.wrench_I.copy()
        dT = self._cF * (ar.omega_eff**2 * ar.thrust_factor - ar.omega**2)  # (6,) N beyond c_F omega^2
        F = dT[:, None] * ar.z_IR
        r = ar.R_IB @ self._geom[0].T  # (3, 6) hubs from the vehicle's origin, in I
        w[:3] += F.sum(0)
        w[3:] += np.cross(r.T, F).sum(0) + (self._kappa * self._geom[2][:, None] * F).sum(0)
        return AeroTelemetry(ar.wind_body_I.copy(), ar.airspeed_B.copy(), ar.thrust_factor.copy(), ar.induced.copy(),
                             w, ar.arm_F_I.copy())


__all__ = ["AeroPlant", "AeroTelemetry", "RAY_PERIOD_S", "RUN_HORIZON_S", "AIR_PERIOD_S", "drag_elements",
           "last_dof", "surface_geoms"]
