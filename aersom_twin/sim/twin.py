"""``Twin``: owns the MuJoCo model and data, steps physics (1 kHz default), runs the plant models
(motors, servo, pneumatics, stiffening layer), applies disturbances, produces sensor data and
ground-truth snapshots, and schedules the flight (200 Hz) and arm (20 Hz) loops on sensor data.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from aersom_twin.arm import arc_from_lengths, inverse_kinematics
from aersom_twin.geometry import matrix_from_quat, rot_z
from aersom_twin.interfaces import (
    ArmLoop,
    Command,
    ExternalForce,
    FlightLoop,
    FlightReference,
    Sensors,
    TwinState,
    VehiclePose,
)
from aersom_twin.params import (
    ARM_CONTROL,
    FLIGHT_CONTROL,
    GRAVITY_M_S2,
    MOCAP,
    PNEUMATICS,
    MotionCaptureParams,
    PneumaticsParams,
)
from aersom_twin.sim import _kernels as _k
from aersom_twin.sim.jamming import StiffeningLayer, _as_slice
from aersom_twin.sim.model import ModelConfig, build_model
from aersom_twin.sim.pneumatics import PneumaticsPlant
from aersom_twin.sim.servo import ServoModel
from aersom_twin.vehicle import Allocation

ENCODER_TICKS_PER_REV = 4096  # Dynamixel XH540 absolute encoder


def _quat_mat(q: np.ndarray) -> np.ndarray:
    """The rotation of the free joint's (4,) quaternion by the compiled formula the motion capture
    uses (a third of ``geometry.matrix_from_quat``'s cost; the two agree to the last bit or so, not
    bit for bit); a broken quaternion raises with matrix_from_quat's message."""
    w, x, y, z = q.tolist()
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (n >= 1e-12 and math.isfinite(n)):
        return matrix_from_quat(q)  # raises with the message
    R = np.empty((3, 3))
    _k.quat_to_matrix(w, x, y, z, R)
    return R


CONTACT_MARGIN_M = 0.05  # clearance kept between the robot's reach and the floor while contacts are skipped
CONTACT_SKIP_MAX_STEPS = 20  # a skipped stretch is re-checked at least every 20 ms
CONTACT_MAX_FALL_ACC_M_S2 = 50.0  # bound on the vehicle's downward acceleration over that stretch (5 g)
MOCAP_RING = 8  # samples the compiled loop may take before Python reads them (it stops then)
MOCAP_NOISE_ROWS = 256  # sensor noise rows drawn at a time (~2 s of mocap samples at 120 Hz)


class SimulationError(RuntimeError):
    """MuJoCo reported an instability (NaN/Inf or a solver warning)."""


@dataclass(frozen=True, kw_only=True)
class TwinConfig:
    """``model``: what to build; ``stiffening_layer``: the arm has the jamming sleeve (paper's
    robot) or not; ``on_stand``: vehicle welded to a test stand at reset; ``p_IB0_m`` / ``yaw0_rad``
    / ``eta0_rad``: reset pose; ``mocap``: sensor model; ``sensor_noise``: off gives exact
    (but still delayed) sensors; ``flight_rate_hz`` / ``arm_rate_hz``: controller schedule."""

    model: ModelConfig = field(default_factory=ModelConfig)
    stiffening_layer: bool = True
    on_stand: bool = False
    p_IB0_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw0_rad: float = 0.0
    eta0_rad: float = 0.0
    mocap: MotionCaptureParams = MOCAP
    pneumatics: PneumaticsParams = PNEUMATICS
    sensor_noise: bool = True
    flight_rate_hz: float = FLIGHT_CONTROL.rate_hz
    arm_rate_hz: float = ARM_CONTROL.rate_hz
    tip_noise_m: float = 0.0003  # assumed: OptiTrack marker on the arm tip, same noise as the vehicle

    def __post_init__(self) -> None:
        if self.flight_rate_hz <= 0 or self.arm_rate_hz <= 0:
            raise ValueError("controller rates must be positive")
        if len(self.p_IB0_m) != 3:
            raise ValueError("p_IB0_m must have 3 entries")


class Twin:
    """The digital twin. Typical use::

        twin = Twin(TwinConfig(), flight=controller, arm=arm_controller)
        twin.reset(seed=0, rotor_speed_rad_s=twin.hover_rotor_speeds())
        twin.set_flight_reference(FlightReference(p_IB_d=np.array([0, 0, 1.0])))
        state = twin.step(5.0)

    API: ``reset(seed, *, p_IB_m, yaw_rad, eta_rad, on_stand, rotor_speed_rad_s, jammed)``;
    ``step(duration_s=None) -> TwinState`` (one physics step by default); ``state()``;
    ``sensors()`` (delayed, noisy; pure: draws no random numbers); ``set_command(cmd | **fields)``
    and ``command``; ``set_flight_reference``/``set_arm_target``/``set_loops`` (controllers run at
    their ``rate_hz`` on ``sensors()``); ``add_disturbance(ExternalForce)``, ``set_tip_force``,
    ``clear_disturbances``; ``set_on_stand(bool)``; ``set_stiffening_layer(bool)``;
    ``hover_wrench_B``/``hover_rotor_speeds``; ``tip_in_S0``, ``chamber_lengths_m``;
    ``body_poses()``/``body_meshes()`` for drawing; ``warnings()``; ``model``/``data``/``dt``/``time_s``.
    Raises ``SimulationError`` when MuJoCo reports an instability.
    """

    def __init__(self, config: TwinConfig = TwinConfig(), *, flight: FlightLoop | None = None, arm: ArmLoop | None = None) -> None:
        self.config = config
        self.model = build_model(config.model)
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        self.flight = flight
        self.arm = arm
        m = self.model
        self.soft = config.model.arm_type == "soft"
        self.layer = StiffeningLayer(m, config.model.sim_arm, config.stiffening_layer) if self.soft else None
        self.pneu = PneumaticsPlant(config.pneumatics, config.model.soft_arm)
        self.servo = ServoModel(config.model.manipulator)
        self.alloc = Allocation(config.model.vehicle)
        vp = config.model.vehicle
        self._cF = vp.thrust_coeff_N_s2
        self._motor_a = math.exp(-self.dt / vp.motor_time_constant_s)
        self._force_per_kpa = config.model.sim_arm.chamber_force_max_n / abs(config.pneumatics.pump_vacuum_kpa)
        self._grip_max = config.model.end_effector_params.gripper_opening_max_m
        self._id_vehicle = m.body("vehicle").id
        self._jnt_free = m.joint("vehicle_free").id
        self._qadr_free = m.jnt_qposadr[self._jnt_free]
        self._dadr_free = m.jnt_dofadr[self._jnt_free]
        self._jnt_rot = m.joint("rotary_hinge").id
        self._qadr_rot = m.jnt_qposadr[self._jnt_rot]
        self._dadr_rot = m.jnt_dofadr[self._jnt_rot]
        self._act_rotor = _as_slice([m.actuator(f"rotor{j + 1}_thrust").id for j in range(6)])
        self._act_servo = m.actuator("rotary_servo").id
        self._act_friction = m.actuator("rotary_gear_friction").id
        sp = config.model.sim_arm
        self._friction_Nm, self._friction_reg = sp.rotary_friction_Nm, sp.rotary_friction_regularization_rad_s
        self._act_chamber = _as_slice([m.actuator(f"chamber{i + 1}_force").id for i in range(3)]) if self.soft else None
        self._ten_chamber = _as_slice([m.tendon(f"chamber{i + 1}").id for i in range(3)]) if self.soft else None
        ee = config.model.end_effector
        self._act_grip = m.actuator("gripper_servo").id if ee == "gripper" else None
        self._act_spindle = m.actuator("bolt_spindle_drive").id if ee == "bolt" else None
        self._jnt_spindle = m.joint("bolt_spindle").id if ee == "bolt" else None
        self._jnt_grip = m.joint("gripper_finger_left").id if ee == "gripper" else None
        self._site_tip = m.site("arm_tip").id
        self._site_ee = m.site("ee").id
        self._id_base = m.body("arm_base").id
        self._eq_stand = m.equality("test_stand").id
        ee_root = m.body("ee_mount").id
        self._ee_bodies = {b for b in range(m.nbody) if self._is_descendant(b, ee_root)}
        # hot-path caches: views into MjData (stable for its lifetime) and constants
        d = self.data
        # (contiguous actuators: slices give views; otherwise write through a scratch array)
        if not isinstance(self._act_rotor, slice) or (self.soft and not isinstance(self._act_chamber, slice)):
            raise RuntimeError("the rotor and chamber actuators must be consecutive (sim/model.py builds them so)")
        self._ctrl_rotor = d.ctrl[self._act_rotor]
        self._ctrl_chamber = d.ctrl[self._act_chamber] if self.soft else None
        # the compiled plant loop (sim/_kernels.py) steps MuJoCo through these pointers
        self._m_ptr, self._d_ptr = int(m._address), int(d._address)
        # arrays the compiled loop holds: updated in place from here on
        self._omega = np.zeros(6)
        self._pressure_meas = np.zeros(3)
        self._tip_force_I = np.zeros(3)
        self._dist_state = np.zeros(2)
        self._ext_wrench_B = np.zeros(6)
        # motion capture: the compiled loop samples into a small ring from pre-drawn noise rows
        self._mc_i = np.zeros(_k.MI_SIZE, np.int64)
        self._mc_f = np.zeros(_k.MF_SIZE)
        self._mc_ring = (np.zeros(MOCAP_RING), np.zeros((MOCAP_RING, 3)), np.zeros((MOCAP_RING, 3, 3)), np.zeros((MOCAP_RING, 3)))
        self._mc_noise = np.zeros((MOCAP_NOISE_ROWS, 6))
        self._mc_tmp = np.zeros((3, 3, 3))
        self._pr_i = np.zeros(1, np.int64)
        self._pr_f = np.zeros(_k.PF_SIZE)
        self._pr_noise = np.zeros((MOCAP_NOISE_ROWS, 3))
        self._mc_tip_noise = np.zeros((MOCAP_NOISE_ROWS, 3))
        self._w_lo, self._w_hi = vp.rotor_speed_min_rad_s, vp.rotor_speed_max_rad_s
        self._wcmd_src = None
        self._wcmd = np.zeros(6)
        self._warn_badqacc = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._site_xpos, self._site_xmat = d.site_xpos, d.site_xmat
        self._xpos, self._xquat = d.xpos, d.xquat
        self._body_names: list[tuple[str, int]] | None = None
        self._qadr_grip = int(m.jnt_qposadr[self._jnt_grip]) if self._jnt_grip is not None else None
        self._qadr_grip_r = int(m.jnt_qposadr[m.joint("gripper_finger_right").id]) if self._jnt_grip is not None else None
        self._qadr_spindle = int(m.jnt_qposadr[self._jnt_spindle]) if self._jnt_spindle is not None else None
        self._jam_on_kpa, self._jam_off_kpa = config.pneumatics.jam_on_kpa, config.pneumatics.jam_off_kpa
        # far above a bare floor nothing can touch: collision detection is skipped there (exact)
        self._contact_free_z_m = self._contact_free_height_m()
        self._contacts_off = False
        self._bind_kernel()
        self.reset(0)
        self._run_kernel(0, False, self.data.time)  # load (or compile) the loop now, not in the first step

    @property
    def omega(self) -> np.ndarray:
        """Rotor speeds (6,) rad/s, the motors' state (the twin's own array)."""
        return self._omega

    @omega.setter
    def omega(self, value: np.ndarray) -> None:
        w = np.asarray(value, float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ValueError(f"rotor speeds must be 6 finite numbers (rad/s), got {value!r}")
        self._omega[:] = w

    # ------------------------------------------------------------------ setup
    def _contact_free_height_m(self) -> float:
        """Height of the vehicle's origin above which no robot geom can reach the floor in any
        configuration (triangle inequality along the kinematic tree: body offsets, slide travel,
        hinge offsets, geom offsets and bounding spheres) plus ``CONTACT_MARGIN_M``; inf when
        the world has anything collidable besides a floor plane (then collisions always run)."""
        m = self.model
        veh = self._id_vehicle
        floor_z, reach = None, 0.0
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            robot = self._is_descendant(b, veh)
            if not robot:
                if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
                    continue
                if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE or b != 0 or floor_z is not None:
                    return math.inf
                floor_z = float(m.geom_pos[g][2])
                continue
            r = float(np.linalg.norm(m.geom_pos[g])) + float(m.geom_rbound[g])
            while b != veh:
                r += float(np.linalg.norm(m.body_pos[b]))
                for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                    r += 2.0 * float(np.linalg.norm(m.jnt_pos[j]))
                    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                        r += float(np.max(np.abs(m.jnt_range[j]))) if m.jnt_limited[j] else math.inf
                b = int(m.body_parentid[b])
            reach = max(reach, r)
        if floor_z is None:
            return -math.inf  # nothing to collide with at all
        return floor_z + reach + CONTACT_MARGIN_M

    def _update_contact_skip(self, n_max: int) -> int:
        """Switch MuJoCo's contact detection off while the robot is out of reach of the floor
        over the next steps (then at most ``CONTACT_SKIP_MAX_STEPS``), on otherwise."""
        q, dq = self._qadr_free, self._dadr_free
        horizon = CONTACT_SKIP_MAX_STEPS * self.dt
        z_low = float(self._qpos[q + 2]) - abs(float(self._qvel[dq + 2])) * horizon - 0.5 * CONTACT_MAX_FALL_ACC_M_S2 * horizon**2
        off = z_low > self._contact_free_z_m
        if off != self._contacts_off:
            self._contacts_off = off
            bit = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
            opt = self.model.opt
            opt.disableflags = (opt.disableflags | bit) if off else (opt.disableflags & ~bit)
        return min(n_max, CONTACT_SKIP_MAX_STEPS) if off else n_max

    def _is_descendant(self, b: int, root: int) -> bool:
        while b > 0:
            if b == root:
                return True
            b = int(self.model.body_parentid[b])
        return False

    def reset(
        self,
        seed: int = 0,
        *,
        p_IB_m: np.ndarray | None = None,
        yaw_rad: float | None = None,
        eta_rad: float | None = None,
        on_stand: bool | None = None,
        rotor_speed_rad_s: np.ndarray | None = None,
        jammed: bool = True,
    ) -> TwinState:
        """Start over from the configured (or given) pose; all randomness from ``seed``."""
        cfg = self.config
        m, d = self.model, self.data
        # every input checked before anything is reset: a bad call leaves the running twin as it was
        p = np.asarray(cfg.p_IB0_m if p_IB_m is None else p_IB_m, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"p_IB_m must be 3 finite numbers (m, in I), got {p!r}")
        if rotor_speed_rad_s is not None and (np.shape(rotor_speed_rad_s) != (6,) or not np.all(np.isfinite(rotor_speed_rad_s))):
            raise ValueError(f"rotor_speed_rad_s must be 6 finite numbers (rad/s), got {rotor_speed_rad_s!r}")
        yaw = cfg.yaw0_rad if yaw_rad is None else float(yaw_rad)
        eta = cfg.eta0_rad if eta_rad is None else float(eta_rad)
        if not (math.isfinite(yaw) and math.isfinite(eta)):
            raise ValueError(f"yaw_rad and eta_rad must be finite, got {yaw!r}, {eta!r}")
        mujoco.mj_resetData(m, d)
        q = self._qadr_free
        d.qpos[q:q + 3] = p
        d.qpos[q + 3:q + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qpos[self._qadr_rot] = eta
        streams = np.random.SeedSequence(int(seed)).spawn(4)
        self._rng_mocap, self._rng_pressure, self._rng_tip, self.rng = (np.random.default_rng(x) for x in streams)
        self.command = Command(jam=jammed)
        self.flight_reference = FlightReference(p_IB_d=p.copy(), R_IB_d=rot_z(yaw))
        self.arm_target_S0_m = np.array([0.0, 0.0, cfg.model.soft_arm.length_m])
        self.omega = np.zeros(6) if rotor_speed_rad_s is None else rotor_speed_rad_s
        self.servo.reset(eta)
        self.pneu.reset()
        if self.layer is not None:
            self.layer.reset(cfg.stiffening_layer, jammed)
        if jammed:
            self.pneu.set_layer_pressure(cfg.pneumatics.pump_vacuum_kpa)
        self._dist_table = np.zeros((0, _k.D_SIZE))
        self._tip_force_I[:] = 0.0
        self._dist_state[:] = (1.0, 0.0)  # (applied forces to clear, tip force on)
        self._ext_wrench_B[:] = 0.0
        self._next_flight = 0.0
        self._next_arm = 0.0
        mc = cfg.mocap
        self._mc_i[:] = 0
        self._mc_f[:] = (0.0, 1.0 / mc.rate_hz, mc.position_noise_m, mc.attitude_noise_rad, cfg.tip_noise_m, float(cfg.sensor_noise))
        self._draw_mocap_noise()
        arm = cfg.model.soft_arm
        self._pr_i[:] = 0
        self._pr_f[:] = (0.0, 1.0 / arm.valve_pwm_hz, arm.pressure_sensor_noise_kpa, *arm.pressure_sensor_range_kpa, float(cfg.sensor_noise))
        self._draw_pressure_noise()
        self._mocap_queue: deque = deque()
        self._mocap_avail: list = []
        self._sensors_cache = None
        self._encoder_res = 2 * math.pi / ENCODER_TICKS_PER_REV / cfg.model.manipulator.gear_ratio
        self._pressure_meas[:] = 0.0
        self._warn0 = 0
        self._nstep = 0
        self._next_check = 20
        self.set_on_stand(cfg.on_stand if on_stand is None else bool(on_stand))
        self._ctrl_cmd = None
        self._ctrl_rotor[:] = self.omega * self.omega * self._cF
        self._apply_tool_controls(self.command)
        mujoco.mj_forward(m, d)
        self._sample_mocap_now()
        self._sample_pressure()
        return self.state()

    # ------------------------------------------------------------------ commands
    def set_command(self, command: Command | None = None, **fields) -> None:
        """Replace the held command, or change some of its fields: ``set_command(jam=False)``."""
        cmd = command if command is not None else self.command
        if fields:
            unknown = set(fields) - set(Command.__dataclass_fields__)
            if unknown:
                raise ValueError(f"unknown command field(s): {', '.join(sorted(unknown))}")
            cmd = replace(cmd, **fields)
        r = np.asarray(cmd.rotor_speed_cmd_rad_s, float)
        pc = np.asarray(cmd.chamber_pressure_cmd_kpa, float)
        if r.shape != (6,) or not np.all(np.isfinite(r)):
            raise ValueError(f"rotor_speed_cmd_rad_s must be 6 finite numbers, got {r!r}")
        if pc.shape != (3,) or not np.all(np.isfinite(pc)):
            raise ValueError(f"chamber_pressure_cmd_kpa must be 3 finite numbers, got {pc!r}")
        for name in ("eta_target_rad", "gripper_opening_m", "spindle_speed_rad_s"):
            if not math.isfinite(getattr(cmd, name)):
                raise ValueError(f"{name} must be finite, got {getattr(cmd, name)!r}")
        self.command = cmd
        self._wcmd_src = None

    def set_flight_reference(self, reference: FlightReference) -> None:
        self.flight_reference = reference

    def set_arm_target(self, p_S0S1_m: np.ndarray) -> None:
        p = np.asarray(p_S0S1_m, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"arm target must be 3 finite numbers (m, in S0), got {p!r}")
        self.arm_target_S0_m = p

    def set_loops(self, *, flight: FlightLoop | None = None, arm: ArmLoop | None = None) -> None:
        """Attach controllers; each runs at its ``rate_hz`` from the next step on."""
        self.flight, self.arm = flight, arm
        self._next_flight = self._next_arm = self.data.time

    def add_disturbance(self, disturbance: ExternalForce) -> None:
        """Apply ``force_I_n`` at ``point_B_m`` of body ``body`` from ``start_s`` for ``duration_s``."""
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, disturbance.body) < 0:
            raise ValueError(f"disturbance body {disturbance.body!r} is not in the model")
        f = np.asarray(disturbance.force_I_n, float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError("disturbance force_I_n must be 3 finite numbers")
        if disturbance.duration_s < 0 or disturbance.ramp_s < 0:
            raise ValueError("disturbance duration_s and ramp_s must be >= 0")
        b = self.model.body(disturbance.body).id
        row = np.zeros(_k.D_SIZE)
        row[[_k.D_START, _k.D_DURATION, _k.D_RAMP, _k.D_BODY]] = (disturbance.start_s, disturbance.duration_s, disturbance.ramp_s, b)
        row[_k.D_FX:_k.D_FZ + 1] = f
        row[_k.D_PX:_k.D_PZ + 1] = np.asarray(disturbance.point_B_m, float)
        row[_k.D_ON_VEHICLE] = float(b == self._id_vehicle or self._is_descendant(b, self._id_vehicle))
        self._dist_table = np.vstack([self._dist_table, row])

    def set_tip_force(self, force_I_n: np.ndarray) -> None:
        """A held force (3,) in I at the arm tip S1 (a hung weight, a test probe) until changed."""
        f = np.asarray(force_I_n, float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError("tip force must be 3 finite numbers")
        self._tip_force_I[:] = f
        self._dist_state[1] = float(np.any(f))

    def clear_disturbances(self) -> None:
        self._dist_table = np.zeros((0, _k.D_SIZE))

    def set_on_stand(self, on_stand: bool) -> None:
        """Weld the vehicle to the test stand where it is now (or release it)."""
        m, d = self.model, self.data
        if on_stand:
            # weld data: anchor(3), relpose pos(3), quat(4), torquescale. body2 = world: the
            # relative pose is the vehicle pose in the world frame, inverted into the vehicle frame
            q = self._qadr_free
            p = d.qpos[q:q + 3].copy()
            quat = d.qpos[q + 3:q + 7].copy()
            R = matrix_from_quat(quat)
            pos_rel = -R.T @ p
            quat_inv = np.array([quat[0], -quat[1], -quat[2], -quat[3]])
            m.eq_data[self._eq_stand, :] = 0.0
            m.eq_data[self._eq_stand, 3:6] = pos_rel
            m.eq_data[self._eq_stand, 6:10] = quat_inv
            m.eq_data[self._eq_stand, 10] = 1.0
            d.qvel[self._dadr_free:self._dadr_free + 6] = 0.0
        d.eq_active[self._eq_stand] = 1 if on_stand else 0
        self.on_stand = bool(on_stand)

    def set_stiffening_layer(self, present: bool) -> None:
        """Mount or remove the stiffening sleeve at run time (bench tests: 'no layer')."""
        if self.layer is None:
            raise ValueError("the rigid arm has no stiffening layer")
        self.layer.set_has_layer(present, self.data.qpos)
        if present and self.command.jam:
            self.layer.set_jammed(True, self.data.qpos)

    # ------------------------------------------------------------------ stepping
    def hover_wrench_B(self) -> np.ndarray:
        """Body wrench (6,) [F_B; tau_B] that cancels gravity on the whole robot as it is now."""
        d = self.data
        q = self._qadr_free
        R = matrix_from_quat(d.qpos[q + 3:q + 7])
        mass = float(self.model.body_subtreemass[self._id_vehicle])
        c_B = R.T @ (d.subtree_com[self._id_vehicle] - d.qpos[q:q + 3])
        F_B = R.T @ np.array([0.0, 0.0, mass * GRAVITY_M_S2])
        return np.concatenate([F_B, np.cross(c_B, F_B)])

    def hover_rotor_speeds(self) -> np.ndarray:
        """Rotor speeds (6,) rad/s from the inverse allocation of ``hover_wrench_B``."""
        return self.alloc.solve(self.hover_wrench_B()).omega_rad_s

    def _apply_tool_controls(self, cmd: Command) -> None:
        d = self.data
        self._ctrl_cmd = (cmd.gripper_opening_m, cmd.spindle_speed_rad_s)
        if self._act_grip is not None:
            d.ctrl[self._act_grip] = min(max(float(cmd.gripper_opening_m), 0.0), self._grip_max) / 2
        if self._act_spindle is not None:
            d.ctrl[self._act_spindle] = cmd.spindle_speed_rad_s

    def _run_loops(self) -> None:
        t = self.data.time
        eps = 1e-9
        flight_due = self.flight is not None and t + eps >= self._next_flight
        arm_due = self.arm is not None and t + eps >= self._next_arm
        if not (flight_due or arm_due):
            return
        sensors = self.sensors()  # pure: both loops of a tick see the same reading
        changes = {}
        if flight_due:
            self._next_flight += 1.0 / getattr(self.flight, "rate_hz", self.config.flight_rate_hz)
            cmd = np.asarray(self.flight.update(sensors, self.flight_reference), float)
            # one sum: NaN/inf propagate into it
            if cmd.shape != (6,) or not math.isfinite(float(cmd.sum())):
                raise SimulationError(f"flight loop returned invalid rotor speeds {cmd!r}")
            changes["rotor_speed_cmd_rad_s"] = cmd
            self._wcmd_src = None  # a controller may hand back the same (refilled) array
        if arm_due:
            self._next_arm += 1.0 / getattr(self.arm, "rate_hz", self.config.arm_rate_hz)
            pc = np.asarray(self.arm.update(sensors, self.arm_target_S0_m), float)
            if pc.shape != (3,) or not math.isfinite(float(pc.sum())):
                raise SimulationError(f"arm loop returned invalid chamber pressures {pc!r}")
            changes["chamber_pressure_cmd_kpa"] = pc
        # dataclasses.replace without its per-call field introspection (the loops run at 200 Hz);
        # Command has no __post_init__ to skip
        new = object.__new__(Command)
        new.__dict__.update(self.command.__dict__)
        new.__dict__.update(changes)
        self.command = new

    def _draw_mocap_noise(self) -> None:
        """The next rows of standard normals: position + attitude from the mocap stream, the tip
        marker's from its own (the same numbers, in the same order, as drawing per sample)."""
        self._mc_noise[:] = self._rng_mocap.standard_normal(self._mc_noise.shape)
        self._mc_tip_noise[:] = self._rng_tip.standard_normal(self._mc_tip_noise.shape)
        self._mc_i[_k.MI_NOISE] = 0

    def _sample_mocap_now(self) -> None:
        """A sample at the current time (reset), the next one a period later."""
        d = self.data
        self._mc_f[_k.MF_NEXT] = d.time + self._mc_f[_k.MF_PERIOD]
        _k.mocap_sample(d.time, self._qpos, int(self._qadr_free), self._site_xpos, d.xpos, d.xmat, int(self._site_tip),
                        int(self._id_base), self._mc_i, self._mc_f, *self._mc_ring, self._mc_noise, self._mc_tip_noise, self._mc_tmp)
        self._pull_mocap()

    def _pull_mocap(self) -> None:
        """New samples from the ring into the latency queue; fresh noise rows when used up."""
        mi = self._mc_i
        ring_t, ring_p, ring_R, ring_tip = self._mc_ring
        n_ring = ring_t.shape[0]
        while mi[_k.MI_PULLED] < mi[_k.MI_COUNT]:
            i = int(mi[_k.MI_PULLED]) % n_ring
            self._mocap_queue.append((float(ring_t[i]), ring_p[i].copy(), ring_R[i].copy(), ring_tip[i].copy()))
            mi[_k.MI_PULLED] += 1
        if mi[_k.MI_NOISE] >= self._mc_noise.shape[0]:
            self._draw_mocap_noise()
        self._release_mocap()

    def _release_mocap(self) -> None:
        t = self.data.time
        lat = self.config.mocap.latency_s
        while self._mocap_queue and self._mocap_queue[0][0] + lat <= t + 1e-9:
            self._mocap_avail.append(self._mocap_queue.popleft())
            if len(self._mocap_avail) > 2:
                self._mocap_avail.pop(0)
        if not self._mocap_avail and self._mocap_queue:
            # before the first sample arrives the bridge repeats the first one
            self._mocap_avail.append(self._mocap_queue[0])

    def _sample_pressure(self) -> None:
        """A pressure reading now (reset); the compiled loop takes the periodic ones."""
        self._refill_pressure_noise()
        _k.pressure_sample(self.pneu.p_chamber_kpa, self._pressure_meas, self._pr_i, self._pr_f, self._pr_noise)

    def _refill_pressure_noise(self) -> None:
        if self._pr_i[0] >= self._pr_noise.shape[0]:
            self._draw_pressure_noise()

    def _draw_pressure_noise(self) -> None:
        """The next rows of standard normals of the pressure sensors (the same numbers, in the
        same order, as drawing per reading)."""
        self._pr_noise[:] = self._rng_pressure.standard_normal(self._pr_noise.shape)
        self._pr_i[0] = 0

    def _physics_steps(self, n_max: int) -> int:
        """Advance up to ``n_max`` physics steps (1 kHz); returns how many were taken. Controllers,
        sensor samples and disturbances run in Python at their times; between them the plant
        and ``mj_step`` run compiled (``_kernels.twin_steps``)."""
        d = self.data
        t = d.time
        if (self.flight is not None and t + 1e-9 >= self._next_flight) or (self.arm is not None and t + 1e-9 >= self._next_arm):
            self._run_loops()
        cmd = self.command
        self._refill_pressure_noise()
        src = cmd.rotor_speed_cmd_rad_s
        if src is not self._wcmd_src:  # clipped motor command, kept until the command array changes
            self._wcmd_src = src
            np.minimum(np.maximum(src, self._w_lo), self._w_hi, out=self._wcmd)
        if self._ctrl_cmd != (cmd.gripper_opening_m, cmd.spindle_speed_rad_s):  # the loops renew the Command at 200 Hz
            self._apply_tool_controls(cmd)
        if self._contact_free_z_m != math.inf:
            n_max = self._update_contact_skip(n_max)
        done = 0
        skip_pneu = False
        while True:
            k, t, code = self._run_kernel(n_max - done, skip_pneu, t)
            done += k
            if code != _k.JAM_SWITCH:
                break
            # this step's pneumatics are done: switch the layer, then finish the step
            if self.layer.jammed:
                self.layer.set_jammed(False, self._qpos)
            else:
                self.layer.set_jammed(True, self._qpos, d.qfrc_bias)
            skip_pneu = True
        if self._mc_i[_k.MI_PULLED] < self._mc_i[_k.MI_COUNT]:
            self._pull_mocap()
        self._nstep += done
        if self._nstep >= self._next_check:  # every 20 steps, and at the end of every step() call
            self._next_check = self._nstep + 20
            self._check()
        return done

    def _run_kernel(self, n: int, skip_pneu: bool, t: float):
        lay, cmd = self.layer, self.command
        if lay is None:
            mode, kf, qc = _k.LAYER_ABSENT, 0.0, math.inf
        else:
            mode = (_k.LAYER_JAMMED if lay.jammed else _k.LAYER_UNJAMMED) if lay.has_layer else _k.LAYER_NO_SLEEVE
            kf, qc = lay._kf, lay._qc
        return _k.twin_steps(
            n, t, skip_pneu,
            self._next_flight if self.flight is not None else math.inf, self._next_arm if self.arm is not None else math.inf,
            self._as_f64(cmd.chamber_pressure_cmd_kpa), bool(cmd.jam), mode, kf, qc, float(cmd.eta_target_rad), self._dist_table,
            *self._kernel_args,
        )

    def _bind_kernel(self) -> None:
        """The arrays the compiled loop works on (stable: every owner updates them in place)."""
        pn, lay, sv, h, d = self.pneu, self.layer, self.servo, self.pneu.hysteresis, self.data
        if lay is None:  # stand-ins of the layer's arrays, same layouts (no recompilation)
            qv, rest, kxy, dkxy, stiff, chamber = np.zeros((1, 3))[:, :2], np.zeros((1, 2)), np.zeros(2), np.zeros(2), np.zeros((1, 3))[:, :2], np.zeros(3)
        else:
            qv, rest, kxy, dkxy, stiff, chamber = lay.qpos_xy_view(self._qpos), lay._rest_xy, lay._k_xy, lay._dk_xy, lay._stiff_xy, self._ctrl_chamber
            if qv is None:
                raise RuntimeError("the arm chain's joints must come in (bend_x, bend_y, axial) order")
        self._kernel_args = (
            self.dt, self._m_ptr, self._d_ptr,
            pn.st, pn.prm, pn.p, pn.on_until, pn.von, pn.duty, h.play.s, h.play.r, h.w, pn.effective_kpa, self._pressure_meas,
            self._jam_on_kpa, self._jam_off_kpa, qv, rest, kxy, dkxy, stiff, chamber, self._force_per_kpa,
            self._omega, self._wcmd, self._motor_a, self._ctrl_rotor, self._cF,
            sv.sv, sv.sp, self._qpos, self._qvel, int(self._qadr_rot), int(self._dadr_rot),
            self._ctrl, int(self._act_servo), int(self._act_friction), self._friction_Nm, self._friction_reg,
            self._dist_state, self._tip_force_I, int(self._site_tip), int(self.model.site_bodyid[self._site_tip]),
            int(self._id_vehicle), d.xfrc_applied, d.xpos, d.xmat, d.xipos, d.site_xpos, self._ext_wrench_B,
            int(self._qadr_free), int(self._id_base), self._mc_i, self._mc_f, *self._mc_ring, self._mc_noise, self._mc_tip_noise,
            self._mc_tmp,
            self._pr_i, self._pr_f, self._pr_noise,
        )

    @staticmethod
    def _as_f64(x) -> np.ndarray:
        return x if type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous else np.ascontiguousarray(x, dtype=float)

    def _check(self) -> None:
        d = self.data
        bad = int(self._warn_badqacc.number)
        if bad > self._warn0 or not math.isfinite(float(np.sum(d.qpos))):
            self._warn0 = bad
            raise SimulationError(f"MuJoCo instability at t = {d.time:.4f} s (bad qacc / NaN)")

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters since reset (name -> count), only the non-zero ones."""
        return {mujoco.mjtWarning(i).name: int(self.data.warning[i].number) for i in range(len(self.data.warning)) if self.data.warning[i].number}

    def step(self, duration_s: float | None = None, *, observe: bool = True) -> TwinState | None:
        """Advance by ``duration_s`` (default one physics step) and return the new state
        (``observe=False``: return None, for a caller that reads only ``vehicle_pose()`` & co.)."""
        n = 1 if duration_s is None else int(round(duration_s / self.dt))
        if duration_s is not None and (not math.isfinite(duration_s) or duration_s < 0):
            raise ValueError(f"duration_s must be >= 0, got {duration_s}")
        while n > 0:
            n -= self._physics_steps(n)
        self._check()
        return self.state() if observe else None

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def eta_rad(self) -> float:
        """True rotary-joint angle, rad."""
        return float(self._qpos[self._qadr_rot])

    def external_wrench_B(self) -> np.ndarray:
        """(6,) the disturbance wrench on the vehicle now, about B's origin, in B (ground truth)."""
        return self._ext_wrench_B.copy()

    # ------------------------------------------------------------------ outputs
    def tip_in_S0(self) -> np.ndarray:
        """True arm tip S1 in the arm base frame S0 (3,), m."""
        return self._p_S0S1()

    def _p_S0S1(self) -> np.ndarray:
        d = self.data
        R0 = d.xmat[self._id_base].reshape(3, 3)
        return R0.T @ (self._site_xpos[self._site_tip] - d.xpos[self._id_base])

    def chamber_lengths_m(self) -> np.ndarray:
        if self.soft:
            return self.data.ten_length[self._ten_chamber].copy()
        return np.full(3, self.config.model.soft_arm.length_m)

    def vehicle_pose(self) -> VehiclePose:
        """True pose and twist of B (``TwinState.vehicle`` without the rest of the state)."""
        q, v = self._qadr_free, self._dadr_free
        qpos, qvel = self._qpos, self._qvel
        R = _quat_mat(qpos[q + 3:q + 7])
        return VehiclePose(p_IB=qpos[q:q + 3].copy(), R_IB=R, v_IB=qvel[v:v + 3].copy(), omega_B=qvel[v + 3:v + 6].copy())

    def _ee_contact_force_I(self) -> np.ndarray:
        m, d = self.model, self.data
        total = np.zeros(3)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            in1, in2 = b1 in self._ee_bodies, b2 in self._ee_bodies
            if in1 == in2:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            f_I = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2, in I
            total += f_I if in2 else -f_I
        return total

    def state(self) -> TwinState:
        d = self.data
        qpos, sx, sm = self._qpos, self._site_xpos, self._site_xmat
        lengths = self.chamber_lengths_m()
        a = arc_from_lengths(lengths, self.config.model.soft_arm)  # Eq.ForwardKin.2-4 on the tendon lengths
        arc = (a.curvature_1_m, a.phi_rad, a.theta_rad, a.length_m)
        sp = self._jnt_spindle
        tip, ee = self._site_tip, self._site_ee
        return TwinState(
            t_s=float(d.time),
            vehicle=self.vehicle_pose(),
            rotor_speed_rad_s=self.omega.copy(),
            eta_rad=float(qpos[self._qadr_rot]),
            eta_rate_rad_s=float(self._qvel[self._dadr_rot]),
            chamber_length_m=lengths,
            chamber_pressure_kpa=self.pneu.p_chamber_kpa.copy(),
            arc=arc,
            p_IS1=sx[tip].copy(),
            R_IS1=sm[tip].reshape(3, 3).copy(),
            p_IE=sx[ee].copy(),
            R_IE=sm[ee].reshape(3, 3).copy(),
            contact_force_I_n=self._ee_contact_force_I() if d.ncon else np.zeros(3),
            external_wrench_B=self._ext_wrench_B.copy(),
            jammed=bool(self.layer.jammed) if self.layer is not None else False,
            gripper_opening_m=float(qpos[self._qadr_grip] + qpos[self._qadr_grip_r]) if self._jnt_grip is not None else 0.0,
            spindle_angle_rad=float(qpos[self._qadr_spindle]) if sp is not None else 0.0,
            on_stand=self.on_stand,
        )

    def sensors(self) -> Sensors:
        """What the onboard software sees now (delayed, noisy); draws no random numbers."""
        d = self.data
        self._release_mocap()
        avail = self._mocap_avail
        last = avail[-1]
        prev = avail[-2] if len(avail) >= 2 else None
        t1, p1, R1, tip = last
        c = self._sensors_cache
        if c is not None and c[0] is last and c[1] is prev:
            # same mocap samples as the last call: the derived twist and chamber lengths are too
            v, omega, lengths = c[2].copy(), c[3].copy(), c[4].copy()
        else:
            if prev is not None and last[0] > prev[0]:
                t0, p0, R0, _ = prev
                h = t1 - t0
                v = (p1 - p0) / h
                dR = R0.T @ R1
                # log map of the small relative rotation, body frame
                ang = math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2)))
                w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
                omega = w * (0.5 if ang < 1e-9 else ang / (2 * math.sin(ang))) / h
            else:
                v, omega = np.zeros(3), np.zeros(3)
            try:
                lengths = inverse_kinematics(tip, self.config.model.soft_arm)
            except ValueError:
                lengths = np.full(3, self.config.model.soft_arm.length_m)
            self._sensors_cache = (last, prev, v.copy(), omega.copy(), lengths.copy())
        eta = float(d.qpos[self._qadr_rot])
        res = self._encoder_res
        eta_meas = round(eta / res) * res
        return Sensors(
            t_s=float(d.time),
            mocap=VehiclePose(p_IB=p1.copy(), R_IB=R1.copy(), v_IB=v, omega_B=omega),
            rotor_speed_rad_s=self.omega.copy(),
            eta_rad=eta_meas,
            eta_rate_rad_s=float(d.qvel[self._dadr_rot]),
            chamber_pressure_kpa=self._pressure_meas.copy(),
            chamber_length_m=lengths,
            p_S0S1_m=tip.copy(),
            jammed=bool(self.command.jam),
        )

    def body_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every named body's pose in I: name -> (p (3,), quat wxyz (4,))."""
        names = self._body_names
        if names is None:
            m = self.model
            names = self._body_names = [(m.body(b).name, b) for b in range(1, m.nbody)]
        xpos, xquat = self._xpos, self._xquat
        return {name: (xpos[b].copy(), xquat[b].copy()) for name, b in names}

    def body_meshes(self):
        """Triangle meshes of every body's visible geoms in the body frame (see sim/meshes.py)."""
        from aersom_twin.sim.meshes import body_meshes

        return body_meshes(self.model)


__all__ = ["SimulationError", "Twin", "TwinConfig"]
