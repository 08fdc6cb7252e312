"""``Twin``: owns the MuJoCo model and data, steps physics (1 kHz default), runs the plant models
(motors, servo, pneumatics, stiffening layer), applies disturbances, produces sensor data and
ground-truth snapshots, and schedules the flight (200 Hz) and arm (20 Hz) loops on sensor data.

Beside it: ``config`` (``TwinConfig``), ``sensors`` (mocap, pressure, encoder), ``contacts``, ``disturbances``,
``aero_plant`` (the air), ``loops`` (controller schedule), ``addresses`` (the compiled model's indices), the
plant models; ``_kernels.twin_steps`` runs the steps between two Python events on one ``TwinArrays`` record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import mujoco
import numpy as np

from aersom_twin.aero.wind import GustConfig, WindConfig
from aersom_twin.arm import arc_from_lengths
from aersom_twin.geometry import matrix_from_quat, rot_z
from aersom_twin.interfaces import (
    ArmLoop,
    Command,
    ExternalForce,
    FlightLoop,
    FlightReference,
    ObservingFlightLoop,
    Sensors,
    TwinState,
    VehiclePose,
    c_float64,
    frozen_new,
)
from aersom_twin.params import GRAVITY_M_S2
from aersom_twin.sim import _kernels as _k
from aersom_twin.sim._snapshot import QUAT_TO_MATRIX, Gather
from aersom_twin.sim.addresses import ModelAddresses
from aersom_twin.sim.aero_plant import AeroPlant
from aersom_twin.sim.config import SimulationError, TwinConfig
from aersom_twin.sim.contacts import ContactSkip, ee_contact_force_I
from aersom_twin.sim.disturbances import Disturbances
from aersom_twin.sim.jamming import StiffeningLayer, absent_layer_arrays
from aersom_twin.sim.loops import LoopSchedule
from aersom_twin.sim.meshes import body_meshes
from aersom_twin.sim.model import build_model
from aersom_twin.sim.pneumatics import PneumaticsPlant
from aersom_twin.sim.sensors import MotionCapture, PressureSensors, RotaryEncoder
from aersom_twin.sim.servo import ServoModel
from aersom_twin.vehicle import Allocation


def _quat_mat(q: np.ndarray) -> np.ndarray:
    """The rotation of the free joint's (4,) quaternion by the compiled formula the motion capture
    uses (a third of ``geometry.matrix_from_quat``'s cost; the two agree to ~1e-16, not bit for
    bit: tests/test_sim_geometry.py); a broken quaternion raises with matrix_from_quat's message."""
    w, x, y, z = q.tolist()
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (n >= 1e-12 and math.isfinite(n)):
        return matrix_from_quat(q)  # raises with the message
    R = np.empty((3, 3))
    _k.quat_to_matrix(w, x, y, z, R)
    return R


class _StateSlices(NamedTuple):
    """Where each ``TwinState`` array lies in the buffer of the twin's state ``Gather`` (R_* row-major 3 x 3)."""

    p_IB: slice
    R_IB: slice
    v_IB: slice
    omega_B: slice
    rotor_speed: slice
    eta: int
    eta_rate: int
    chamber_length: slice
    chamber_pressure: slice
    p_IS1: slice
    R_IS1: slice
    p_IE: slice
    R_IE: slice
    external_wrench: slice
    grip: tuple[int, int] | None
    spindle: int | None


@dataclass(frozen=True, kw_only=True)
class AirSettling:
    """The steady start ``Twin.settle_in_air`` found: the observer starts at ``force_I_n`` (3,) in I and
    ``torque_B_nm`` (3,) about B's origin in B; ``residual_hold`` (6,) the stand's mean wrench in the last
    round (force in I, torque in B: what is left unsettled); ``rotor_speed_rad_s`` (6,) the start speeds."""

    force_I_n: np.ndarray
    torque_B_nm: np.ndarray
    residual_hold: np.ndarray
    rotor_speed_rad_s: np.ndarray


class Twin:
    """The digital twin. Typical use::

        twin = build_twin(TwinConfig(), flight=controller, arm=arm_controller)  # reset to hover
        twin.set_flight_reference(FlightReference(p_IB_d=np.array([0, 0, 1.0])))
        state = twin.step(5.0)

    API: ``reset(seed, *, p_IB_m, yaw_rad, eta_rad, on_stand, rotor_speed_rad_s, jammed)``;
    ``step(duration_s=None) -> TwinState`` (one physics step by default); ``state()``;
    ``sensors()`` (delayed, noisy; pure: draws no random numbers); ``set_command(cmd | **fields)``
    and ``command``; ``set_flight_reference``/``set_arm_target``/``set_loops`` (controllers run at
    their ``rate_hz`` on ``sensors()``); ``add_disturbance(ExternalForce)``, ``set_tip_force``,
    ``clear_disturbances``; ``settle_in_air()`` (a steady start in air); ``set_on_stand(bool)``;
    ``set_stiffening_layer(bool)``;
    ``hover_wrench_B``/``hover_rotor_speeds``; ``tip_in_S0``, ``chamber_lengths_m``;
    ``body_poses()``/``body_meshes()`` for drawing; ``warnings()``; ``model``/``data``/``dt``/``time_s``;
    ``config`` (resolved) and ``robot`` (its parameters); ``addr`` (model indices).
    Raises ``SimulationError`` when MuJoCo reports an instability.
    """

    def __init__(self, config: TwinConfig | None = None, *, flight: FlightLoop | None = None,
                 arm: ArmLoop | None = None) -> None:
        config = TwinConfig() if config is None else config
        self.config = config = config.resolve()
        self.robot = robot = config.robot
        self.model = m = build_model(config.model, robot)
        self.data = d = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        self.loops = LoopSchedule(flight, arm, flight_rate_hz=config.flight_rate_hz, arm_rate_hz=config.arm_rate_hz)
        self.addr = a = ModelAddresses.of(m)
        self.soft = config.model.arm_type == "soft"
        self.layer = StiffeningLayer(m, robot.sim_arm, config.stiffening_layer) if self.soft else None
        self.pneu = PneumaticsPlant(robot.pneumatics, robot.soft_arm)
        self.servo = ServoModel(robot.manipulator)
        self.alloc = Allocation(robot.vehicle)
        self.mocap = MotionCapture(robot.mocap, robot.soft_arm, tip_noise_m=config.tip_noise_m,
                                   noise=config.sensor_noise)
        self.pressure = PressureSensors(robot.soft_arm, noise=config.sensor_noise)
        self.encoder = RotaryEncoder(robot.manipulator)
        self.disturbances = Disturbances(m, a.vehicle)
        self.aero = AeroPlant(m, d, a, config, self.dt)  # the air: wind, rotor aerodynamics, drag
        # far above a bare floor nothing can touch: collision detection is skipped there (exact)
        self.contacts = ContactSkip(m, a.vehicle, a.q_free, a.d_free, self.dt)
        vp = robot.vehicle
        self._cF = vp.thrust_coeff_N_s2
        self._w_lo, self._w_hi = vp.rotor_speed_min_rad_s, vp.rotor_speed_max_rad_s
        self._grip_max = robot.end_effector.gripper_opening_max_m
        # hot-path caches: views into MjData (stable for its lifetime); contiguous actuators give views
        self._ctrl_rotor = d.ctrl[a.act_rotor]
        self._ctrl_chamber = d.ctrl[a.act_chamber] if self.soft else None
        self._qpos, self._qvel = d.qpos, d.qvel
        self._site_xpos, self._site_xmat = d.site_xpos, d.site_xmat
        self._xpos, self._xquat = d.xpos, d.xquat
        # MuJoCo's checks of each step: on a bad qpos / qvel / qacc it warns and resets the data (time 0, qpos0)
        self._warn_bad = tuple((name, d.warning[w]) for name, w in (
            ("qpos", mujoco.mjtWarning.mjWARN_BADQPOS), ("qvel", mujoco.mjtWarning.mjWARN_BADQVEL),
            ("qacc", mujoco.mjtWarning.mjWARN_BADQACC)))
        self._t_run_start = 0.0
        self._omega = np.zeros(6)  # the motors' state (the compiled loop holds it)
        self._wcmd_src = None
        self._wcmd = np.zeros(6)
        self._body_names: list[str] | None = None
        self._sensors_key: tuple | None = None  # sensors(): one reading per state (see there)
        self._sensors_last: Sensors | None = None
        # by address (see _kernels.TwinArrays): the record keeps its arrays alive as long as the tables
        self._record = self._bind_kernel()
        self._table, self._floats, _ = _k.twin_tables(self._record)
        self._state_gather, self._state_at = self._bind_state()
        self.reset(0)
        self._run_kernel(0, False, d.time)  # load (or compile) the loop now, not in the first step

    def __reduce_ex__(self, protocol):  # what copy.copy, copy.deepcopy and pickle all call
        # the compiled loop holds this twin's arrays by address: a copy would step the original's memory
        raise TypeError("a Twin cannot be copied or pickled: build another (sim.build_twin) from its config")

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
        self._sensors_key = None

    def _bind_kernel(self) -> _k.TwinArrays:
        """The record the compiled loop works on (stable: every owner updates its arrays in place)."""
        m, d, a, robot = self.model, self.data, self.addr, self.robot
        pn, h, sv = self.pneu, self.pneu.hysteresis, self.servo
        mc, pr, dist = self.mocap, self.pressure, self.disturbances
        if self.layer is None:
            lay, chamber = absent_layer_arrays(), np.zeros(3)
        else:
            lay, chamber = self.layer.kernel_arrays(self._qpos), self._ctrl_chamber
        sp = robot.sim_arm
        return _k.TwinArrays(
            dt=self.dt, m_ptr=int(m._address), d_ptr=int(d._address),
            pn_st=pn.st, pn_prm=pn.prm, p_chamber=pn.p, on_until=pn.on_until, valve_on=pn.von, duty=pn.duty,
            play_s=h.play.s, play_r=h.play.r, play_w=h.w, p_effective=pn.effective_kpa, p_meas=pr.meas,
            jam_on_kpa=robot.pneumatics.jam_on_kpa, jam_off_kpa=robot.pneumatics.jam_off_kpa,
            q_xy=lay.q_xy, rest_xy=lay.rest_xy, k_xy=lay.k_xy, dk_xy=lay.dk_xy, stiff_xy=lay.stiff_xy,
            ctrl_chamber=chamber, force_per_kpa=sp.chamber_force_max_n / abs(robot.pneumatics.pump_vacuum_kpa),
            omega=self._omega, w_cmd=self._wcmd, motor_a=math.exp(-self.dt / robot.vehicle.motor_time_constant_s),
            ctrl_rotor=self._ctrl_rotor, c_F=self._cF,
            sv=sv.sv, sp=sv.sp, qpos=self._qpos, qvel=self._qvel, q_rot=a.q_rot, d_rot=a.d_rot, ctrl=d.ctrl,
            act_servo=a.act_servo, act_friction=a.act_friction, friction_Nm=sp.rotary_friction_Nm,
            friction_reg=sp.rotary_friction_regularization_rad_s,
            dist_state=dist.state, tip_F=dist.tip_force_I, tip_site=a.site_tip, tip_body=a.body_tip, vehicle=a.vehicle,
            xfrc=d.xfrc_applied, xpos=d.xpos, xmat=d.xmat, xipos=d.xipos, site_xpos=d.site_xpos,
            ext_wrench_B=dist.ext_wrench_B,
            q_free=a.q_free, base=a.arm_base, mc_i=mc.mc_i, mc_f=mc.mc_f, ring_t=mc.ring_t, ring_p=mc.ring_p,
            ring_R=mc.ring_R, ring_tip=mc.ring_tip, mc_noise=mc.noise, mc_tip_noise=mc.tip_noise, mc_tmp=mc.tmp,
            pr_i=pr.pr_i, pr_f=pr.pr_f, pr_noise=pr.noise,
        )

    def _bind_state(self) -> tuple[Gather, _StateSlices]:
        """What ``state()`` copies, as one gather of the twin's arrays (fixed for its lifetime)."""
        g, a, d = Gather(), self.addr, self.data
        qpos, qvel, q, v = self._qpos, self._qvel, a.q_free, a.d_free

        def one(array: np.ndarray, i: int) -> int:
            return g.add(array, i, 1).start

        def site(i: int) -> tuple[slice, slice]:
            return g.add(self._site_xpos, 3 * i, 3), g.add(self._site_xmat, 9 * i, 9)

        if self.soft:
            idx = np.arange(self.model.ntendon)[a.ten_chamber]
            pieces = [g.add(d.ten_length, int(i), 1) for i in idx]
            lengths = slice(pieces[0].start, pieces[-1].stop)
        else:
            self._rigid_lengths = np.full(3, self.robot.soft_arm.length_m)
            lengths = g.add(self._rigid_lengths, 0, 3)
        p_IB, R_IB = g.add(qpos, q, 3), g.add(qpos, q + 3, 4, QUAT_TO_MATRIX)
        v_IB, omega_B = g.add(qvel, v, 3), g.add(qvel, v + 3, 3)
        rotor, eta, eta_rate = g.add(self._omega, 0, 6), one(qpos, a.q_rot), one(qvel, a.d_rot)
        pressure = g.add(self.pneu.p_chamber_kpa, 0, 3)
        (p_IS1, R_IS1), (p_IE, R_IE) = site(a.site_tip), site(a.site_ee)
        wrench = g.add(self.disturbances.ext_wrench_B, 0, 6)
        grip = (one(qpos, a.q_grip_left), one(qpos, a.q_grip_right)) if a.q_grip_left is not None else None
        spindle = one(qpos, a.q_spindle) if a.q_spindle is not None else None
        return g, _StateSlices(p_IB, R_IB, v_IB, omega_B, rotor, eta, eta_rate, lengths, pressure, p_IS1, R_IS1,
                               p_IE, R_IE, wrench, grip, spindle)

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
        cfg, a = self.config, self.addr
        m, d = self.model, self.data
        # every input checked before anything is reset: a bad call leaves the running twin as it was
        p = np.asarray(cfg.p_IB0_m if p_IB_m is None else p_IB_m, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"p_IB_m must be 3 finite numbers (m, in I), got {p!r}")
        if rotor_speed_rad_s is not None and (np.shape(rotor_speed_rad_s) != (6,)
                                              or not np.all(np.isfinite(rotor_speed_rad_s))):
            raise ValueError(f"rotor_speed_rad_s must be 6 finite numbers (rad/s), got {rotor_speed_rad_s!r}")
        yaw = cfg.yaw0_rad if yaw_rad is None else float(yaw_rad)
        eta = cfg.eta0_rad if eta_rad is None else float(eta_rad)
        if not (math.isfinite(yaw) and math.isfinite(eta)):
            raise ValueError(f"yaw_rad and eta_rad must be finite, got {yaw!r}, {eta!r}")
        self._reset_kwargs = dict(seed=seed, p_IB_m=p_IB_m, yaw_rad=yaw_rad, eta_rad=eta_rad, on_stand=on_stand,
                                  rotor_speed_rad_s=rotor_speed_rad_s, jammed=jammed)
        mujoco.mj_resetData(m, d)
        q = a.q_free
        d.qpos[q:q + 3] = p
        d.qpos[q + 3:q + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qpos[a.q_rot] = eta
        streams = np.random.SeedSequence(int(seed)).spawn(5)  # the fifth: the air (wind, rotor vibration)
        rng_mocap, rng_pressure, rng_tip, self.rng = (np.random.default_rng(x) for x in streams[:4])
        self.aero.reset(streams[4])
        self.command = Command(jam=jammed)
        self.flight_reference = FlightReference(p_IB_d=p.copy(), R_IB_d=rot_z(yaw))
        self.arm_target_S0_m = np.array([0.0, 0.0, self.robot.soft_arm.length_m])
        self.omega = np.zeros(6) if rotor_speed_rad_s is None else rotor_speed_rad_s
        self.servo.reset(eta)
        self.pneu.reset()
        if self.layer is not None:
            self.layer.reset(cfg.stiffening_layer, jammed)
        if jammed:
            self.pneu.set_layer_pressure(self.robot.pneumatics.pump_vacuum_kpa)
        self.disturbances.reset()
        self.loops.reset()
        self.mocap.reset(rng_mocap, rng_tip)
        self.pressure.reset(rng_pressure)
        self._warn0 = 0
        self._nstep = 0
        self._sensors_key = None
        self._next_check = 20
        self.set_on_stand(cfg.on_stand if on_stand is None else bool(on_stand))
        self._ctrl_cmd = None
        self._ctrl_rotor[:] = self.omega * self.omega * self._cF
        self._apply_tool_controls(self.command)
        mujoco.mj_forward(m, d)
        self.mocap.sample_now(d.time, self._qpos, a.q_free, self._site_xpos, d.xpos, d.xmat, a.site_tip, a.arm_base)
        self.pressure.sample(self.pneu.p_chamber_kpa)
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
        cmd.check()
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
        self.loops.attach(flight, arm, self.data.time)

    @property
    def flight(self) -> FlightLoop | None:
        return self.loops.flight

    @property
    def arm(self) -> ArmLoop | None:
        return self.loops.arm

    def add_disturbance(self, disturbance: ExternalForce) -> None:
        """Apply ``force_I_n`` at ``point_B_m`` of body ``body`` from ``start_s`` for ``duration_s``."""
        self.disturbances.add(disturbance)

    def set_tip_force(self, force_I_n: np.ndarray) -> None:
        """A held force (3,) in I at the arm tip S1 (a hung weight, a test probe) until changed."""
        self.disturbances.set_tip_force(force_I_n)

    def clear_disturbances(self) -> None:
        self.disturbances.clear()

    def set_wind(self, wind: WindConfig, *, aerodynamics: bool | None = None) -> None:
        """Change the air at run time: ``wind`` from now on (gust times are twin times), and the air
        switched on or off when ``aerodynamics`` is given (a twin built in vacuum can be put in air).
        Not thread-safe by itself: a live twin's caller holds its control lock (the compiled loop reads the
        wind's arrays by address; the air keeps the replaced ones alive one change longer, no more)."""
        if not isinstance(wind, WindConfig):
            raise TypeError(f"wind must be an aero.WindConfig, got {type(wind).__name__}")
        self.aero.set_wind(wind, self.time_s)
        if aerodynamics is not None:
            self.aero.enabled = bool(aerodynamics)

    def add_gust(self, gust: GustConfig) -> None:
        """A 1 - cosine gust (``at_s`` a twin time) on top of the wind as it is (only felt in air). Like
        ``set_wind``, under the caller's control lock on a live twin."""
        if not isinstance(gust, GustConfig):
            raise TypeError(f"gust must be an aero.GustConfig, got {type(gust).__name__}")
        self.aero.add_gust(gust)

    def set_on_stand(self, on_stand: bool) -> None:
        """Weld the vehicle to the test stand where it is now (or release it)."""
        m, d, eq = self.model, self.data, self.addr.eq_stand
        if on_stand:
            # weld data: anchor(3), relpose pos(3), quat(4), torquescale. body2 = world: the
            # relative pose is the vehicle pose in the world frame, inverted into the vehicle frame
            q = self.addr.q_free
            p = d.qpos[q:q + 3].copy()
            quat = d.qpos[q + 3:q + 7].copy()
            R = matrix_from_quat(quat)
            pos_rel = -R.T @ p
            quat_inv = np.array([quat[0], -quat[1], -quat[2], -quat[3]])
            m.eq_data[eq, :] = 0.0
            m.eq_data[eq, 3:6] = pos_rel
            m.eq_data[eq, 6:10] = quat_inv
            m.eq_data[eq, 10] = 1.0
            d.qvel[self.addr.d_free:self.addr.d_free + 6] = 0.0
        d.eq_active[eq] = 1 if on_stand else 0
        self.on_stand = bool(on_stand)

    def set_stiffening_layer(self, present: bool) -> None:
        """Mount or remove the stiffening sleeve at run time (bench tests: 'no layer')."""
        if self.layer is None:
            raise ValueError("the rigid arm has no stiffening layer")
        self.layer.set_has_layer(present, self.data.qpos)
        if present and self.command.jam:
            self.layer.set_jammed(True, self.data.qpos)

    def settle_in_air(self, *, rounds: int = 3, hold_s: float = 1.0) -> AirSettling | None:
        """Start hovering in steady air, as after a takeoff much longer than the flight controller's
        observer takes to converge (K_e 0.25 /s: 4 s), not with the air switched on at t = 0. In air the
        rotors' wake pushes on the arm and the tool from the first step (0.3 N m on the paper's robot
        hovering at eta = 0), which the observer would take back only over ~30 s, the paper's attitude
        gains tilting the robot meanwhile.

        Each round restarts the twin as it was reset, welds the vehicle to the stand where it is,
        starts the observer at the current guess, flies the flight loop ``hold_s`` (the arm loop off)
        and takes the mean wrench the stand held over the second half: released, the robot would
        feel minus that, so the guess moves by it (a Newton step: the control wrench follows the
        estimate one to one; the rounds replay the same seeded air, so the second already lands on
        the mean of that window). The air is not steady (the wake's load follows the motors' speed
        noise and the arm's swing: +-0.04 N m over seconds on the paper's robot), hence a window of a
        second, not a tick. Then the twin restarts once more, rotors at the last round's mean
        speeds, the observer at the guess, the loops, command, flight reference and arm target as they
        were. The same seed gives the same start. Call right after ``reset`` with the loops attached,
        before disturbances are added. Returns None and changes nothing in vacuum, on the stand, or
        for a flight loop without an observer (not an ``ObservingFlightLoop``)."""
        flight, arm = self.loops.flight, self.loops.arm
        if not self.aero.enabled or self.on_stand or not isinstance(flight, ObservingFlightLoop):
            return None
        if self.data.time != 0.0:
            raise RuntimeError(f"settle_in_air runs right after reset (twin time 0), not at t = {self.data.time:.3f} s")
        if rounds < 1 or not hold_s > 0.0:
            raise ValueError(f"settle_in_air needs rounds >= 1 and hold_s > 0, got {rounds}, {hold_s}")
        kwargs = dict(self._reset_kwargs)
        held = (self.command, self.flight_reference, self.arm_target_S0_m)
        ticks = max(2, int(round(hold_s * flight.rate_hz)))
        first_averaged = ticks // 2
        F_I, tau_B = np.zeros(3), np.zeros(3)
        for _ in range(rounds):
            self._restart(kwargs, held, flight, None)
            flight.preset_external_wrench(F_I, tau_B)
            self.set_on_stand(True)
            hold, omega = np.zeros(6), np.zeros(6)
            for i in range(ticks):
                self.step(1.0 / flight.rate_hz, observe=False)
                if i >= first_averaged:
                    hold += self._stand_wrench()
                    omega += self.omega
            hold, omega = hold / (ticks - first_averaged), omega / (ticks - first_averaged)
            F_I, tau_B = F_I - hold[:3], tau_B - hold[3:]
        kwargs["rotor_speed_rad_s"] = omega
        self._restart(kwargs, held, flight, arm)
        flight.preset_external_wrench(F_I, tau_B)
        return AirSettling(force_I_n=F_I, torque_B_nm=tau_B, residual_hold=hold, rotor_speed_rad_s=omega)

    def _restart(self, kwargs: dict, held: tuple, flight: ObservingFlightLoop, arm: ArmLoop | None) -> None:
        self.reset(**kwargs)
        command, reference, target = held
        self.set_command(command)
        self.set_flight_reference(reference)
        self.set_arm_target(target)
        flight.reset()
        self.set_loops(flight=flight, arm=arm)

    def _stand_wrench(self) -> np.ndarray:
        """(6,) the stand weld's generalized force on the vehicle's free joint in the last step: force in
        I, torque about B's origin in B (the free joint's coordinates); floor contacts excluded."""
        m, d = self.model, self.data
        rows = (d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == self.addr.eq_stand)
        f = np.where(rows, d.efc_force, 0.0)
        q = np.zeros(m.nv)
        mujoco.mj_mulJacTVec(m, d, q, f)
        return q[self.addr.d_free:self.addr.d_free + 6]

    # ------------------------------------------------------------------ stepping
    def hover_wrench_B(self) -> np.ndarray:
        """Body wrench (6,) [F_B; tau_B] that cancels gravity on the whole robot as it is now."""
        d, veh = self.data, self.addr.vehicle
        q = self.addr.q_free
        R = matrix_from_quat(d.qpos[q + 3:q + 7])
        mass = float(self.model.body_subtreemass[veh])
        c_B = R.T @ (d.subtree_com[veh] - d.qpos[q:q + 3])
        F_B = R.T @ np.array([0.0, 0.0, mass * GRAVITY_M_S2])
        return np.concatenate([F_B, np.cross(c_B, F_B)])

    def hover_rotor_speeds(self) -> np.ndarray:
        """Rotor speeds (6,) rad/s from the inverse allocation of ``hover_wrench_B``."""
        return self.alloc.solve(self.hover_wrench_B()).omega_rad_s

    def _apply_tool_controls(self, cmd: Command) -> None:
        d, a = self.data, self.addr
        self._ctrl_cmd = (cmd.gripper_opening_m, cmd.spindle_speed_rad_s)
        if a.act_grip is not None:
            d.ctrl[a.act_grip] = min(max(float(cmd.gripper_opening_m), 0.0), self._grip_max) / 2
        if a.act_spindle is not None:
            d.ctrl[a.act_spindle] = cmd.spindle_speed_rad_s

    def _run_loops(self) -> None:
        changes = self.loops.run(self.data.time, self.sensors, self.flight_reference, self.arm_target_S0_m)
        if changes is None:
            return
        if "rotor_speed_cmd_rad_s" in changes:
            self._wcmd_src = None  # a controller may hand back the same (refilled) array
        # dataclasses.replace without its per-call field introspection (the loops run at 200 Hz)
        self.command = frozen_new(Command, **{**self.command.__dict__, **changes})

    def _physics_steps(self, n_max: int) -> int:
        """Advance up to ``n_max`` physics steps (1 kHz); returns how many were taken. Controllers,
        sensor samples and disturbances run in Python at their times; between them the plant
        and ``mj_step`` run compiled (``_kernels.twin_steps``)."""
        d = self.data
        t = d.time
        if self.loops.due(t):
            self._run_loops()
        cmd = self.command
        self.pressure.refill()
        src = cmd.rotor_speed_cmd_rad_s
        if src is not self._wcmd_src:  # clipped motor command, kept until the command array changes
            self._wcmd_src = src
            np.minimum(np.maximum(src, self._w_lo), self._w_hi, out=self._wcmd)
        if self._ctrl_cmd != (cmd.gripper_opening_m, cmd.spindle_speed_rad_s):  # the loops renew the Command at 200 Hz
            self._apply_tool_controls(cmd)
        n_max = self.contacts.steps(self._qpos, self._qvel, n_max)
        self._t_run_start = t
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
        if self.mocap.has_new_samples():
            self.mocap.pull(d.time)
        self._nstep += done
        if self._nstep >= self._next_check:  # every 20 steps, and at the end of every step() call
            self._next_check = self._nstep + 20
            self._check()
        return done

    def _run_kernel(self, n: int, skip_pneu: bool, t: float):
        lay, cmd = self.layer, self.command
        mode, kf, qc = (_k.LAYER_ABSENT, 0.0, math.inf) if lay is None else lay.kernel_state()
        t_flight, t_arm = self.loops.deadlines()
        air = None  # vacuum: the loop compiled without the air
        if self.aero.enabled:  # the air prepared for the run (which it bounds)
            t_flight = min(t_flight, self.aero.before_run(t))
            air = self.aero.table
        return _k.twin_steps(
            n, t, skip_pneu, t_flight, t_arm, c_float64(cmd.chamber_pressure_cmd_kpa), bool(cmd.jam), mode, kf, qc,
            float(cmd.eta_target_rad), self.disturbances.table, self._table, self._floats, air,
        )

    def _check(self) -> None:
        (_, wp), (_, wv), (_, wa) = self._warn_bad
        bad = wp.number + wv.number + wa.number
        if bad > self._warn0:
            self._warn0 = bad
            kinds = ", ".join(f"bad {name}" for name, w in self._warn_bad if w.number)
            raise SimulationError(f"MuJoCo instability after t = {self._t_run_start:.4f} s ({kinds}: NaN, Inf or "
                                  "beyond 1e10; MuJoCo reset its state, so the run cannot go on)")
        if not math.isfinite(float(self._qpos.sum())):  # the method: no np.sum dispatch
            raise SimulationError(f"MuJoCo instability at t = {self.data.time:.4f} s (NaN in the state)")

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters since reset (name -> count), only the non-zero ones."""
        w = self.data.warning
        return {mujoco.mjtWarning(i).name: int(w[i].number) for i in range(len(w)) if w[i].number}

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
        return float(self._qpos[self.addr.q_rot])

    def external_wrench_B(self) -> np.ndarray:
        """(6,) the disturbance wrench on the vehicle now, about B's origin, in B (ground truth)."""
        return self.disturbances.ext_wrench_B.copy()

    # ------------------------------------------------------------------ outputs
    def tip_in_S0(self) -> np.ndarray:
        """True arm tip S1 in the arm base frame S0 (3,), m."""
        d, a = self.data, self.addr
        R0 = d.xmat[a.arm_base].reshape(3, 3)
        return R0.T @ (self._site_xpos[a.site_tip] - d.xpos[a.arm_base])

    def chamber_lengths_m(self) -> np.ndarray:
        if self.soft:
            return self.data.ten_length[self.addr.ten_chamber].copy()
        return np.full(3, self.robot.soft_arm.length_m)

    def vehicle_pose(self) -> VehiclePose:
        """True pose and twist of B (``TwinState.vehicle`` without the rest of the state)."""
        q, v = self.addr.q_free, self.addr.d_free
        qpos, qvel = self._qpos, self._qvel
        R = _quat_mat(qpos[q + 3:q + 7])
        return frozen_new(
            VehiclePose, p_IB=qpos[q : q + 3].copy(), R_IB=R, v_IB=qvel[v : v + 3].copy(),
            omega_B=qvel[v + 3 : v + 6].copy(),
        )

    def state(self) -> TwinState:
        """Ground truth now; its arrays are views of one new buffer (``_bind_state``'s gather)."""
        d, a, at = self.data, self.addr, self._state_at
        buf, quaternion_ok = self._state_gather.take()
        q = a.q_free
        R_IB = buf[at.R_IB].reshape(3, 3) if quaternion_ok else _quat_mat(self._qpos[q + 3:q + 7])  # (raises)
        lengths = buf[at.chamber_length]
        arc = arc_from_lengths(lengths, self.robot.soft_arm)  # Eq.ForwardKin.2-4 on the tendon lengths
        item = buf.item
        return frozen_new(
            TwinState,
            t_s=float(d.time),
            vehicle=frozen_new(VehiclePose, p_IB=buf[at.p_IB], R_IB=R_IB, v_IB=buf[at.v_IB], omega_B=buf[at.omega_B]),
            rotor_speed_rad_s=buf[at.rotor_speed],
            eta_rad=item(at.eta),
            eta_rate_rad_s=item(at.eta_rate),
            chamber_length_m=lengths,
            chamber_pressure_kpa=buf[at.chamber_pressure],
            arc=(arc.curvature_1_m, arc.phi_rad, arc.theta_rad, arc.length_m),
            p_IS1=buf[at.p_IS1],
            R_IS1=buf[at.R_IS1].reshape(3, 3),
            p_IE=buf[at.p_IE],
            R_IE=buf[at.R_IE].reshape(3, 3),
            contact_force_I_n=ee_contact_force_I(self.model, d, a.ee_bodies) if d.ncon else np.zeros(3),
            external_wrench_B=buf[at.external_wrench],
            jammed=bool(self.layer.jammed) if self.layer is not None else False,
            gripper_opening_m=item(at.grip[0]) + item(at.grip[1]) if at.grip is not None else 0.0,
            spindle_angle_rad=item(at.spindle) if at.spindle is not None else 0.0,
            on_stand=self.on_stand,
        )

    def sensors(self) -> Sensors:
        """What the onboard software sees now (delayed, noisy); draws no random numbers. The same
        snapshot again while nothing it reads has changed (no physics step, reset, rotor-speed set,
        valve command or joint write since): the runner reads it after a tick and the flight loop
        at the start of the next one."""
        d, a = self.data, self.addr
        key = (self._nstep, d.time, self.command.jam, self._qpos[a.q_rot], self._qvel[a.d_rot])
        if key == self._sensors_key:
            return self._sensors_last
        mc = self.mocap.reading(d.time)
        self._sensors_key = key
        self._sensors_last = s = frozen_new(
            Sensors,
            t_s=float(d.time),
            mocap=mc.pose,
            rotor_speed_rad_s=self.omega.copy(),
            eta_rad=self.encoder.read(float(d.qpos[self.addr.q_rot])),
            eta_rate_rad_s=float(d.qvel[self.addr.d_rot]),
            chamber_pressure_kpa=self.pressure.meas.copy(),
            chamber_length_m=mc.chamber_length_m,
            p_S0S1_m=mc.p_S0S1_m,
            jammed=bool(self.command.jam),
        )
        return s

    def body_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every named body's pose in I: name -> (p (3,), quat wxyz (4,))."""
        if self._body_names is None:
            m = self.model
            self._body_names = [m.body(b).name for b in range(1, m.nbody)]
        rows = slice(1, None)  # every body but the world, in id order: one copy of each table, its rows viewed
        return dict(zip(self._body_names, zip(self._xpos[rows].copy(), self._xquat[rows].copy())))

    def body_meshes(self) -> dict:
        """Triangle meshes of every body's visible geoms in the body frame (see sim/meshes.py)."""
        return body_meshes(self.model)


__all__ = ["AirSettling", "SimulationError", "Twin", "TwinConfig"]
