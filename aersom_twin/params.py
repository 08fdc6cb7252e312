"""Every physical number of the twin, with its source.

Sources are the paper's labels (``Table_Parameter``, ``Table_Symbol``, section names of
``paper/aersom.tex``), a datasheet of the named hardware, or ``assumed: <why>``.
Derived constants are computed here, never typed twice. SI units throughout.

Each section is a frozen dataclass whose defaults are the paper's robot; ``RobotParams`` bundles
one of each, and that value is what the code passes down to whatever builds a model, a controller
or a mission. A parameter file overrides fields of it (``aersom_twin.params_file``).
``PAPER_ROBOT`` is the paper's robot; there are no per-section module constants: code that runs a
robot takes its sections from the ``RobotParams`` it is given (docs/architecture.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

GRAVITY_M_S2 = 9.81  # Table_Symbol: g = 9.81
E3 = (0.0, 0.0, 1.0)  # Table_Symbol: e_3


@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """The tilted hexarotor (System Overview, Table_Parameter, Eq.FlightDyn.*)."""

    total_mass_kg: float = 8.875  # System Overview + Table_Parameter M: m_s, measured by scale
    inertia_B_kgm2: tuple[float, float, float] = (0.1560, 0.1568, 0.2908)  # Table_Parameter M: J_b (CAD)
    tilt_deg: float = 30.0  # Table_Symbol alpha; System Overview
    rotor_spacing_m: float = 1.200  # System Overview: symmetrical rotor spacing 1200 mm (motor-to-opposite-motor)
    # D of Eq.FlightDyn.3: vehicle centre to the tilt centre of rotor 1 (along x_B). Half the spacing.
    # H of Eq.FlightDyn.3: tilt centre to the rotor-propeller centre.
    # assumed: the motor sits 40 mm above the arm tube on its tilted mount (typical EOLO V5210 mount height).
    rotor_offset_H_m: tuple[float, float, float] = (0.0, 0.0, 0.040)
    # c_F of Eq.FlightDyn.5. assumed: a 17x6.2 in propeller gives ~25 N at ~5000 rpm (523.6 rad/s)
    # on the EOLO V5210 (typical static-thrust tables for 17 in carbon props), so c_F = 25/523.6^2.
    thrust_coeff_N_s2: float = 25.0 / 523.6**2
    # c_tau of Eq.FlightDyn.6. assumed: drag-torque/thrust ratio of 0.016 m, typical for 17 in props.
    torque_coeff_Nm_s2: float = 0.016 * 25.0 / 523.6**2
    # assumed: V5210 ~340 KV on 6S (22.2 V nominal) loaded to ~6600 rpm -> 690 rad/s max.
    rotor_speed_max_rad_s: float = 690.0
    # assumed: ESCs cannot spin a prop backwards; a small idle floor is 0 so the allocation may fully unload a rotor.
    rotor_speed_min_rad_s: float = 0.0
    # assumed: first-order motor+prop time constant 40 ms (17 in props on 50 A ESCs: 30-60 ms).
    motor_time_constant_s: float = 0.040
    # assumed: rotor-propeller group mass for the visual/inertial split of the body (V5210 ~ 0.24 kg + prop).
    rotor_group_mass_kg: float = 0.28
    # assumed: landing gear foot offset below the centre (wire of the robust flight test attaches here).
    landing_gear_foot_B_m: tuple[float, float, float] = (0.0, 0.30, -0.32)

    @property
    def tilt_rad(self) -> float:
        return math.radians(self.tilt_deg)

    @property
    def rotor_offset_D_m(self) -> tuple[float, float, float]:
        return (self.rotor_spacing_m / 2.0, 0.0, 0.0)

    @property
    def inertia_matrix_B_kgm2(self) -> np.ndarray:
        return np.diag(self.inertia_B_kgm2)

    @property
    def rotor_speed_sq_max(self) -> float:
        return self.rotor_speed_max_rad_s**2

    @property
    def weight_n(self) -> float:
        return self.total_mass_kg * GRAVITY_M_S2


@dataclass(frozen=True, kw_only=True)
class ManipulatorParams:
    """Rotary mechanism + soft arm lumped as in Eq.FlightControl.0 (Table_Parameter m_m, J_m)."""

    mass_kg: float = 2.497  # Table_Parameter m_m
    inertia_kgm2: tuple[float, float, float] = (0.0276, 0.1150, 0.1418)  # Table_Parameter J_m (about its CoM)
    # assumed: the rotary joint axis (y_B) passes 0.18 m below the body centre, under the hub.
    p_BM_m: tuple[float, float, float] = (0.0, 0.0, -0.18)
    # assumed: rigid link from the rotary joint to the soft-arm base, along x_M. Chosen so J_m's
    # yy/zz components (0.115/0.142 kg m^2) match a 2.5 kg assembly whose mass spreads to ~0.35 m.
    link_length_m: float = 0.35
    # assumed: centre of mass of the rotating assembly (gear 1.4 kg at the joint, link, arm, tool)
    # on x_M, 0.10 m from the joint axis. Used by the model builder and by W_m (Eq.FlightControl.0).
    com_M_m: tuple[float, float, float] = (0.10, 0.0, 0.0)
    gear_ratio: float = 5.0  # System Overview: transmission ratio approximately 1:5
    # Dynamixel XH540-W270-R datasheet: stall torque 9.9 N m at 12 V, no-load 46 rpm at 12 V.
    servo_stall_torque_Nm: float = 9.9
    servo_no_load_speed_rad_s: float = 46.0 * 2.0 * math.pi / 60.0
    # Robust Flight Test / fig_Exp1_Snapshot: the rotary mechanism rotates with 0.48 rad/s.
    profile_speed_rad_s: float = 0.48
    # assumed: Dynamixel profile acceleration setting giving a 0.2 s ramp to 0.48 rad/s.
    profile_accel_rad_s2: float = 2.4
    # assumed: drag chains and the support plates bound the joint to +-120 deg.
    angle_limit_deg: float = 120.0
    # assumed: the Dynamixel's position loop (P 800 / D 0 in register units) as joint-side gains.
    servo_kp_Nm_rad: float = 400.0
    servo_kd_Nm_s_rad: float = 25.0
    servo_ki_Nm_rad_s: float = 40.0

    @property
    def joint_speed_max_rad_s(self) -> float:
        return self.servo_no_load_speed_rad_s / self.gear_ratio

    @property
    def joint_torque_max_Nm(self) -> float:
        return self.servo_stall_torque_Nm * self.gear_ratio


# Eq.IKArm.4: chamber i at 120 deg steps from +y_S0
_CHAMBER_ANGLES_RAD: tuple[float, float, float] = tuple(  # type: ignore[assignment]
    2.0 * math.pi / 3.0 * i + math.pi / 2.0 for i in range(3))


@dataclass(frozen=True, kw_only=True)
class SoftArmParams:
    """The pneumatic soft arm (Soft Structure, Eq.ForwardKin.2-7, Eq.IKArm.1-4)."""

    length_m: float = 0.165  # Soft Structure: Ø68 x 165 mm without actuation
    diameter_m: float = 0.068  # Soft Structure
    mass_kg: float = 0.151  # Soft Structure: total weight about 151 g
    holder_pitch_m: float = 0.015  # Constant Curvature Model Validation: holders every 15 mm
    # h of Table_Symbol: radius of the chamber axes. assumed and calibrated: the paper gives the
    # workspace (fig_forwardKin(c): 138 x 158 x 42 mm) but not h or the contraction range. A grid
    # search over (h, l_min) with l_max = 165 mm (experiments/workspace.py) gives h = 12 mm and
    # l_min = 145 mm (12 % contraction): 138.6 x 155.2 x 42.7 mm. Three Ø20 mm bellows at 12 mm
    # radius fit inside the Ø68 mm arm with the chain-mail layer and membranes around them.
    chamber_radius_h_m: float = 0.012
    chamber_length_min_m: float = 0.145
    # Soft Structure: bellows are depressurised to shorten; free length = arm length.
    chamber_length_max_m: float = 0.165
    # G2BK1268S 12 V vacuum pump: max vacuum about -60 kPa (datasheet class of 12 V micro diaphragm pumps).
    pressure_min_kpa: float = -60.0
    pressure_max_kpa: float = 0.0  # atmospheric: the chambers are only depressurised
    # SMC ZSE30A: range 0 to -101 kPa, repeatability +-0.2 % F.S. -> noise sigma ~0.2 kPa.
    pressure_sensor_noise_kpa: float = 0.2
    pressure_sensor_range_kpa: tuple[float, float] = (-101.0, 0.0)
    # assumed: 12V-H103 micro ON/OFF valves switched by PWM at 50 Hz (relay board limit ~100 Hz).
    valve_pwm_hz: float = 50.0
    # Table_Parameter: k_i, k_d of Eq.ArmControl.3
    k_i: float = 0.15
    k_d: float = 0.5

    @property
    def n_holders(self) -> int:
        return int(round(self.length_m / self.holder_pitch_m))

    @property
    def chamber_angles_rad(self) -> tuple[float, float, float]:
        """Angle of chamber i in the x-y plane of S0 (Eq.IKArm.4: chamber 1 on +y_S0)."""
        return _CHAMBER_ANGLES_RAD  # the same for every arm: computed once (the IK reads it per mocap sample)


@dataclass(frozen=True, kw_only=True)
class FlightControlParams:
    """Gains of the robust flight controller (Table_Parameter)."""

    kp_diag: tuple[float, ...] = (20.0, 20.0, 20.0, 0.3, 0.3, 0.3)  # K_p = M^-1 diag(20 I3, 0.3 I3)
    kv_diag: tuple[float, ...] = (12.0, 12.0, 12.0, 0.2, 0.2, 0.2)  # K_v = M^-1 diag(12 I3, 0.2 I3)
    ke_diag: tuple[float, ...] = (1.2, 1.2, 1.2, 0.25, 0.25, 0.25)  # K_e = diag(1.2 I3, 0.25 I3)
    rate_hz: float = 200.0  # Experimental Settings: flight controller at 200 Hz


@dataclass(frozen=True, kw_only=True)
class ArmControlParams:
    rate_hz: float = 20.0  # Experimental Settings: soft-arm controller at 20 Hz
    # Eq.ArmControl.5 state boundaries (mm)
    state_edges_mm: tuple[float, ...] = (-8.0, -2.0, -0.5, 0.5, 2.0, 8.0)


@dataclass(frozen=True, kw_only=True)
class MotionCaptureParams:
    """OptiTrack over a wireless router (Experimental Settings)."""

    rate_hz: float = 120.0  # assumed: OptiTrack Prime streaming at 120 Hz
    latency_s: float = 0.010  # assumed: ~5 ms tracking + ~5 ms Wi-Fi hop
    position_noise_m: float = 0.0003  # assumed: sub-millimetre OptiTrack noise
    attitude_noise_rad: float = math.radians(0.05)  # assumed


@dataclass(frozen=True, kw_only=True)
class EndEffectorParams:
    gripper_opening_max_m: float = 0.042  # fig_Exp3_Snapshot(a): maximum opening 42 mm
    gripper_mass_kg: float = 0.12  # assumed: XC330-T288 (23 g) + printed fingers and bracket
    camera_probe_mass_kg: float = 0.06  # assumed: small USB camera in a printed probe
    bolt_installer_mass_kg: float = 0.16  # assumed: XC330-T288 spindle drive + M18 socket
    # assumed: XC330-T288-T no-load 114 rpm at 12 V drives gripper and spindle
    spindle_speed_rad_s: float = 114.0 * 2.0 * math.pi / 60.0
    spindle_stall_torque_Nm: float = 0.92  # XC330-T288-T datasheet: 0.92 N m at 12 V
    # Tool lengths: arm tip S1 to the tool point E, along z_S1 (T_S1E is a pure translation).
    # assumed: fig_endEffector shows each tool about as long as the Ø68 mm arm is wide or longer;
    # camera probe ~100 mm (USB camera + contact cap), gripper ~90 mm to the finger pads,
    # bolt installer ~120 mm to the socket face (spindle drive + M18 socket).
    camera_probe_length_m: float = 0.100
    gripper_length_m: float = 0.090
    bolt_installer_length_m: float = 0.120


@dataclass(frozen=True, kw_only=True)
class TaskParams:
    line_diameter_m: float = 0.009  # fig_Exp3_Snapshot(a): transmission line width 9 mm
    line_push_force_n: float = 15.0  # Dynamic Transmission-Line Grasping: ~15 N pushes
    bolt_diameter_m: float = 0.018  # Peg-in-Hole: M18 x 50 mm
    bolt_length_m: float = 0.050
    bolt_thread_pitch_m: float = 0.0025  # ISO 261 coarse pitch of M18
    hole_diameter_m: float = 0.0356  # Peg-in-Hole: 35.6 mm
    hole_chamfer_deg: float = 8.0  # Peg-in-Hole: upper surface inclined ~8 deg
    hole_play_m: float = 0.0088  # Peg-in-Hole: play of +-8.8 mm
    blade_contact_points: int = 20  # fig_Exp4_Snapshot: 20 random points


@dataclass(frozen=True, kw_only=True)
class BatteryParams:
    capacity_mah: float = 16000.0  # Discussions: 16000mAh-6S-25C LiPo
    cells: int = 6
    voltage_full_v: float = 25.0  # Discussions: 25.0 V -> 22.5 V in about 8.4 min
    voltage_end_v: float = 22.5
    endurance_s: float = 8.4 * 60.0


@dataclass(frozen=True, kw_only=True)
class SimParams:
    physics_rate_hz: float = 1000.0  # assumed: 1 kHz physics resolves the 200 Hz controller and the arm's contacts


@dataclass(frozen=True, kw_only=True)
class LayerStiffness:
    """Passive stiffness of the simulated soft-arm chain for one stiffening-layer configuration
    (sim/jamming.py). Per bending hinge (11 segments x 2 hinges) and per axial slide. The hinge
    stiffness depends on the bend state of the rest shape (straight -> 90 deg, blended by
    (theta/90deg)^2) and on direction (in/out of the bending plane), and hardens with deflection
    from the rest shape: k_secant = k (1 + (dq / hardening_rad)^2); a negative hardening_rad
    softens instead: k_f + (k - k_f) / (1 + (dq / hardening_rad)^2) with k_f the unjammed
    straight stiffness (jammed layers start to slip but keep the elastomer's stiffness)."""

    bend_straight_Nm_rad: float
    bend_in_plane_90_Nm_rad: float
    bend_out_plane_90_Nm_rad: float
    hardening_rad: float
    axial_N_m: float
    bend_damping_Nms_rad: float
    axial_damping_Ns_m: float


@dataclass(frozen=True, kw_only=True)
class SimArmParams:
    """Soft-arm chain, rotary-joint and tool numbers of the MuJoCo twin (sim/)."""

    # calibrated to fig_stiffnessTest (push forces at 20 mm: free-hanging 0.511/1.491/4.583 N,
    # axial 90 deg 1.373/4.542/8.817 N, tangential 90 deg 0.879/6.063/11.671 N) and to
    # fig_softPerformance (droop differences 16/20 mm at 150/350 g) by running the twin's bench
    # tests: `python -m aersom_twin.sim.calibrate` (sim/calibrate.py): bend stiffnesses by secant
    # iteration on the nine forces, hardening angles from the grid q_u in {0.2, 0.15, 0.12} x
    # q_j in {-0.08, -0.07} (150 g / 350 g differences: q_u 0.2 -> 13.4 / 25.6 mm, 0.15 -> 13.1 /
    # 23.9 mm, 0.12 -> 12.7 / 22.3 mm; q_j moves them < 0.1 mm; chosen 0.15 / -0.08). Damping and axial
    # stiffness are assumed (silicone bellows are heavily damped; the axial stiffness keeps the
    # unpressurised chambers near 165 mm when one contracts, as the kinematic model assumes). Known
    # limit: these viscous axial dampings leave the vehicle's 8.9 kg on the 11 segments in series at
    # zeta ~0.001, so a tool pressed on a surface in flight bounces (~3.6 Hz on the nut). Damping that
    # mode at zeta 0.3 (2.3-4.0 kN s/m per segment) removed the bounce but slowed the chamber
    # contraction and made the paper table worse (80 vs 85 of 156 rows agreeing); a viscoelastic
    # per-segment model would need arm damping data the paper lacks.
    # unjammed axial_N_m: calibrated to the kinematic model's chamber range (SoftArmParams
    # l_min = 145 mm): three bellows at radius h are the arm's elastic element, so a segment's
    # axial stiffness is ~2 k_bend / h^2 (~142 kN/m with the secant bend stiffness at the workspace
    # bend). 150 kN/m gives: all three chambers at -60 kPa -> 145.0 mm (was 155 mm at 300 kN/m) and
    # chamber 1 alone at -60 kPa -> 144.6 / 165.3 / 165.3 mm (was 147.9 / 168.6 / 168.6 mm).
    # unjammed bend_damping_Nms_rad: calibrated to an assumed damping ratio zeta = 0.3 of the arm's
    # first swing mode with its 120 g gripper (assumed: the chain-mail rings rub on each other and
    # on the membrane, and the corrugated polyethylene bellows are lossy; soft bellows arms with a
    # fabric/mail sleeve ring down with zeta ~0.2-0.4; 0.3 is the middle). Free swing after a 0.3 N
    # tip push, arm up: 0.10 -> zeta 0.14 (2.3 Hz, each period 0.42 of the previous); 0.22 -> 0.30.
    none: LayerStiffness = LayerStiffness(
        bend_straight_Nm_rad=2.158, bend_in_plane_90_Nm_rad=3.164, bend_out_plane_90_Nm_rad=2.269,
        hardening_rad=math.inf, axial_N_m=300000.0, bend_damping_Nms_rad=0.05, axial_damping_Ns_m=5.0)
    unjammed: LayerStiffness = LayerStiffness(
        bend_straight_Nm_rad=7.062, bend_in_plane_90_Nm_rad=9.895, bend_out_plane_90_Nm_rad=16.48, hardening_rad=0.15,
        axial_N_m=150000.0, bend_damping_Nms_rad=0.22, axial_damping_Ns_m=8.0)
    jammed: LayerStiffness = LayerStiffness(
        bend_straight_Nm_rad=27.23, bend_in_plane_90_Nm_rad=26.94, bend_out_plane_90_Nm_rad=36.47, hardening_rad=-0.08,
        axial_N_m=450000.0, bend_damping_Nms_rad=0.3, axial_damping_Ns_m=20.0)
    # assumed: numerical armature so the stiff jammed hinges of 14 g segments stay stable at 1 kHz
    # (omega = sqrt(k / I) well under 2/dt); armature does not change static results.
    bend_armature_kgm2: float = 1.5e-4
    axial_armature_kg: float = 0.25
    # assumed: chain-mail and holders stop a 15 mm segment at 20 deg bend / 3 mm contraction
    bend_limit_rad: float = math.radians(20.0)
    axial_limit_m: float = 0.003
    # effective pull of one chamber at -60 kPa (bellows area x pressure, minus wall stiffness).
    # calibrated to fig_forwardKin(c) (138 x 158 x 42 mm) with the simulated sweep of
    # experiments/workspace.py (sim/calibrate.py): 78 N -> 138.5 x 151.3 x 37.2 mm, 82 N ->
    # 142.2 x 155.0 x 39.5 mm, 86 N -> 145.7 x 158.4 x 41.8 mm (chosen: worst axis +5.6 %)
    chamber_force_max_n: float = 86.0
    # assumed: gear backlash/bearing losses of the rotary mechanism, joint side
    rotary_damping_Nms_rad: float = 0.5
    rotary_armature_kgm2: float = 0.05  # assumed: XH540 rotor inertia reflected through 1:5
    rotary_friction_Nm: float = 0.2
    # Coulomb friction regularised linearly below this speed (explicit at 1 kHz: the slope
    # 0.2 N m / 0.01 rad/s = 20 N m s/rad stays far inside dt * slope / I < 2 for I ~ 0.1 kg m^2)
    rotary_friction_regularization_rad_s: float = 0.01
    gripper_kp_N_m: float = 2000.0  # assumed: XC330 position loop stiffness at the finger
    gripper_force_max_n: float = 15.0  # assumed: XC330-T288 0.92 N m on a ~25 mm finger lever / 2.5 safety
    # XC330-T288 no-load 114 rpm on the ~25 mm finger lever: the fingers close at most this fast. The
    # motor's torque falls linearly with speed (back EMF), so its force is the servo's minus a damping
    # F_max / v_max (gripper_finger_damping_Ns_m). Without it 15 N on ~30 g fingers closed at ~4 m/s,
    # tunnelled through the 9 mm line and ran 9 mm past the closed stop.
    gripper_no_load_speed_m_s: float = 114.0 * 2.0 * math.pi / 60.0 * 0.025
    # assumed: the rack-and-pinion between the fingers as a spring-damper (a small servo gripper's
    # gear train yields ~0.4 mm when one finger is blocked at full force: F_max / 2k); its mode
    # (two ~28 g fingers incl. armature) stays at omega dt ~1.2 at 1 kHz, damped near critical
    gripper_sync_stiffness_N_m: float = 20000.0
    gripper_sync_damping_Ns_m: float = 30.0
    gripper_stop_beyond_travel_m: float = 0.002  # assumed: finger stops 2 mm past the servo's travel
    spindle_kv_Nms_rad: float = 0.1  # assumed: velocity loop of the spindle servo

    @property
    def gripper_finger_damping_Ns_m(self) -> float:
        """Per finger: the servo's force acts half on each finger (rack and pinion), so the
        no-load closing speed F_max / (2 c) is the motor's."""
        return self.gripper_force_max_n / (2.0 * self.gripper_no_load_speed_m_s)


@dataclass(frozen=True, kw_only=True)
class PneumaticsParams:
    """Pneumatics plant of the twin (sim/pneumatics.py). Its own hysteresis parameters: the arm
    controller must identify them, never import them."""

    pump_vacuum_kpa: float = -60.0  # G2BK1268S class 12 V pump (SoftArmParams.pressure_min_kpa)
    # assumed: ~20 ml chamber + tubing evacuated through a 1 mm valve orifice: 63 % in 0.25 s
    evacuate_time_constant_s: float = 0.25
    vent_time_constant_s: float = 0.20  # assumed: venting to atmosphere is a little faster
    # assumed: the valve driver's proportional correction on the sensed pressure (duty per kPa)
    driver_gain_per_kpa: float = 0.05
    # bellows hysteresis (Prandtl-Ishlinskii): effective pressure = a1 p + a2 p^2/60 + sum w_i play_{r_i}(p)
    # assumed: loops of ~10 % of the range, wider on release than on suction (asymmetric).
    # The play weights were doubled from (0.08, 0.08, 0.06, 0.04): the isotonic test on the twin
    # measured a loop of only ~5 % of the stroke with them (0.98 mm over 20 mm); hyst_linear
    # lowered 0.72 -> 0.487 so the pull at -60 kPa on a suction sweep is unchanged (63.1 kPa
    # effective, the workspace calibration of chamber_force_max_n).
    hyst_linear: float = 0.487
    hyst_quadratic: float = 0.10
    hyst_play_radii_kpa: tuple[float, ...] = (2.0, 5.0, 9.0, 14.0)
    hyst_play_weights: tuple[float, ...] = (0.16, 0.16, 0.12, 0.08)
    # stiffening-layer circuit (u_s, Eq.StiffeningLayer.1)
    layer_evacuate_time_constant_s: float = 0.15  # assumed: small layer volume
    layer_vent_time_constant_s: float = 0.10
    jam_on_kpa: float = -35.0  # assumed: layers lock once the sleeve is below -35 kPa
    jam_off_kpa: float = -15.0  # and release above -15 kPa


@dataclass(frozen=True, kw_only=True)
class DepthCameraParams:
    """Intel RealSense D435i depth stream (End-Effector Trajectory Generation: the target points are
    measured offline with a D435i). Datasheet figures unless marked."""

    width_px: int = 848  # D435i datasheet: 848 x 480 is Intel's recommended best-depth mode
    height_px: int = 480
    hfov_deg: float = 87.0  # D435i datasheet: depth FOV 87 x 58 deg
    vfov_deg: float = 58.0
    baseline_m: float = 0.050  # D435i datasheet: 50 mm stereo baseline
    # Intel "Tuning depth cameras for best performance": RMS depth error = z^2 * subpixel / (f_px * baseline);
    # subpixel 0.08 is the typical value that note quotes for D4xx.
    subpixel_rms: float = 0.08
    min_range_m: float = 0.20  # assumed: D435i min-Z is ~0.2 m at 848 x 480 (datasheet gives ~0.28 m at 1280 x 720)
    max_range_m: float = 3.0  # assumed: beyond ~3 m the 2 % accuracy spec no longer holds
    # assumed: stereo matching fails on surfaces seen at grazing incidence; dropout probability
    # rises linearly from 0 at 65 deg to 1 at 85 deg between ray and surface normal.
    grazing_start_deg: float = 65.0
    grazing_end_deg: float = 85.0
    random_dropout: float = 0.005  # assumed: 0.5 % isolated invalid pixels
    flying_pixel_fraction: float = 0.001  # assumed: 0.1 % pixels with a gross depth error (outliers)


@dataclass(frozen=True, kw_only=True)
class BladeParams:
    """Lab-scale wind-turbine blade of Physical Interaction with Wind Turbine Blade (fig_Exp4_Snapshot).
    assumed: the paper shows a ~1 m blade section but gives no dimensions; NACA 44xx sections,
    linear chord taper, thickness taper and twist are typical of small-turbine blades."""

    span_m: float = 1.0
    root_chord_m: float = 0.22
    tip_chord_m: float = 0.09
    root_thickness: float = 0.18  # NACA 4418 at the root
    tip_thickness: float = 0.12  # NACA 4412 at the tip
    max_camber: float = 0.04  # NACA 4 4xx: 4 % camber
    camber_position: float = 0.4  # NACA 4 4xx: at 40 % chord
    root_twist_deg: float = 12.0
    tip_twist_deg: float = 0.0
    pitch_axis_chord_fraction: float = 0.25  # sections twist about the quarter-chord line
    # assumed scene placement: span along y_I, chord vertical, suction side facing -x_I (towards a
    # robot approaching along +x), pitch axis at x = 1.0 m, z = 1.2 m (hover height of the tests).
    p_I_m: tuple[float, float, float] = (1.0, 0.0, 1.2)


@dataclass(frozen=True, kw_only=True)
class AeroParams:
    """Rotor and airframe aerodynamics of the twin (aersom_twin/aero/). The paper gives none of these;
    each is a cited model constant, a scaling of one, or assumed. Derived coefficients (the rotor drag
    k_h, the scaled rolling moment, the blade pitch that trims c_F) are computed from these and from
    ``VehicleParams`` by ``aersom_twin.aero.aero_coefficients``, never typed twice."""

    air_density_kg_m3: float = 1.225  # ISA sea level (ISO 2533:1975)
    rotor_radius_m: float = 17.0 * 0.0254 / 2.0  # System Overview: EOLO CN17*6.2 inch propellers (17 in diameter)
    # H-force D = k_h omega v_inplane per rotor. RotorPy's Hummingbird (rotorpy/vehicles/hummingbird_params.py:
    # k_d = 1.19e-4, k_eta = 5.57e-6, rotor_radius = 0.10 m) has D/T = (k_d/k_eta) R mu = 2.14 mu; scaled at equal
    # advance ratio mu = v/(omega R): k_h = 2.14 c_F / R (~9.0e-4 N/(rad/s m/s) here). Dimensionless ratio stored.
    h_force_per_thrust_advance: float = 1.19e-4 / 5.57e-6 * 0.10
    # Rolling moment M = k_roll omega v_inplane (PX4 Gazebo motor model, sitl_gazebo iris:
    # rollingMomentCoefficient 1e-6 for a 10 in propeller). assumed: scaled by (R/R_ref)^4 (moment ~ rho omega v R^4).
    rolling_moment_coeff_ref_N_s2: float = 1.0e-6
    rolling_moment_ref_radius_m: float = 10.0 * 0.0254 / 2.0  # the 10 in propeller of that coefficient
    # Blade element + momentum inflow (Leishman, Principles of Helicopter Aerodynamics, 2nd ed., Eq. 3.72/Ch. 3:
    # C_T = (sigma a / 2)(theta_75/3 (1 + 3/2 mu^2) - lambda/2)), used for translational lift and axial inflow.
    # assumed: two blades of ~30 mm chord at 3/4 radius (17 in carbon props): sigma = 2 c / (pi R) = 0.088.
    rotor_solidity: float = 0.088
    # assumed: 2-D lift slope 2 pi reduced for low Reynolds number (~1e5) and tip losses: 5.7 /rad.
    blade_lift_slope_per_rad: float = 5.7
    # Airframe drag F = -1/2 rho Cd A_axis |v| v per body axis (Hoerner, Fluid-Dynamic Drag, 1965: bluff bodies
    # Cd 1.0-1.2; 1.1 taken). assumed areas: hub, six arm tubes, battery and landing gear seen along x_B, y_B
    # (~0.12 m^2 each by the hexagonal symmetry) and from above (~0.30 m^2; rotor discs excluded, they are rotors).
    body_drag_coeff: float = 1.1
    body_area_B_m2: tuple[float, float, float] = (0.12, 0.12, 0.30)
    # Circular cylinder in cross flow at Re ~1e4-1e5 (the 68 mm soft arm at 2-20 m/s): Cd ~1.2 (Hoerner 1965, Ch. 3).
    arm_drag_coeff: float = 1.2
    # Ground effect, Cheeseman & Bennett (ARC R&M 3021, 1955): T/T_inf = 1 / (1 - (R/4z)^2 / (1 + (V/v_i)^2)).
    # The formula diverges at z/R = 0.25 and was checked against data only above z/R ~0.5, so z is capped at
    # 0.5 R (T/T_inf <= 4/3): assumed. Landed, the rotors are ~0.36 m (1.7 R) up, so the cap binds only in a crash.
    # z is the distance along the rotor's axis to the surface (assumed for inclined rotors, an extrapolation:
    # aersom_twin/aero/proximity.py), as for the ceiling effect's d.
    ground_effect_cap_radii: float = 0.5
    # Ceiling effect, Sanchez-Cuevas, Heredia & Ollero, "Multirotor UAS for bridge inspection by contact using the
    # ceiling effect", ICUAS 2017: T/T_inf = 1 / (1 - (1/K1) (R/(d + K2))^2), fitted K1 = 6.924, K2 = 3.782 (cm)
    # (the values as quoted from that fit; the paper was not at hand to re-check them). assumed: K2 taken relative
    # to a 10 in (12.7 cm radius) rotor, 0.298 R, so the fit scales with rotor size; a 17 in rotor, and any d
    # beyond the fit's ~2 R, is an extrapolation. Capped like the ground effect at d = 0.5 R (T/T_inf <= 1.29).
    ceiling_k1: float = 6.924
    ceiling_k2_radii: float = 3.782 / 12.7
    ceiling_effect_cap_radii: float = 0.5
    # Rotor wake on the arm: momentum-theory slipstream (on-axis u = v_i (1 + s/sqrt(s^2 + R^2)) -> 2 v_i, contracted
    # to R/sqrt(2)). assumed: it stays coherent for 4 R below the disc (propeller slipstreams break down after ~1-2
    # diameters), then spreads like a round turbulent jet: half-width growth 0.094 per unit distance (Hussein, Capp &
    # George, J. Fluid Mech. 258, 1994; Pope, Turbulent Flows, 2000, Table 5.1), momentum flux (= thrust) conserved.
    wake_core_length_radii: float = 4.0
    wake_half_width_growth: float = 0.094


@dataclass(frozen=True, kw_only=True)
class VibrationParams:
    """Rotor vibration and speed noise of the twin (aersom_twin/aero/vibration.py). All assumed: the paper
    reports no vibration data."""

    # assumed: EOLO CN17*6.2 carbon propeller ~50 g (17 in carbon props weigh 40-60 g).
    prop_mass_kg: float = 0.050
    # assumed: props balanced to ISO 21940-11 grade G6.3 (e_per omega_max = 6.3 mm/s at the maximum service
    # speed, VehicleParams.rotor_speed_max_rad_s) -> unbalance U = m e_per ~0.46 g mm, F = U omega^2 once per rev.
    balance_grade_mm_s: float = 6.3
    blade_count: int = 2  # EOLO CN17*6.2: two-blade propeller
    # assumed: 1 % thrust ripple at blade-pass frequency (blade passing the arm tube under it; bench measurements
    # of small props show 1-3 % blade-pass thrust fluctuation).
    blade_pass_ripple_fraction: float = 0.01
    # Per-rotor speed jitter, first-order Gauss-Markov on omega with the motor's time constant as correlation time
    # (the rotor's inertia filters anything faster: electrical commutation ripple at kHz is gone). Neither reference
    # simulator measures it: PX4's Gazebo motor model (sitl_gazebo src/gazebo_motor_model.cpp) has none, only a
    # first-order lag; RotorPy (rotorpy/vehicles/hummingbird_params.py) adds motor_noise_std = 50 rad/s white noise
    # to a 0.5 kg quadrotor's command, a robustness setting, not a measurement. assumed: 0.25 % rms. The Pixhawk's
    # PWM steps are 1 us of a 1000 us range (0.1 % of throttle) and the ESC holds a duty cycle, so what varies per
    # rotor and slowly is a few such steps of inflow and supply variation; battery sag is common to all six rotors
    # (thrust, not torque) and slow. 2 % rms (the earlier value) is 4 % rms thrust, ~0.6 N per rotor at hover: a
    # torque the paper's attitude stiffness (0.3 N m/rad) would answer with tens of degrees, which the flown robot
    # under its Pixhawk did not show. Measured with the paper's gains in calm air, the wake on the arm off
    # (docs/architecture.md, "The air and the paper's gains"; settled start): 0.25 % -> 2-4 deg, 1 % -> 9-15 deg.
    motor_speed_noise_fraction: float = 0.0025
    motor_speed_noise_time_constant_s: float = 0.040


@dataclass(frozen=True, kw_only=True)
class RobotParams:
    """One robot: every parameter section, as a value passed down to whatever builds a model, a
    controller or a mission. ``RobotParams()`` is the paper's robot; a parameter file overrides
    fields of it (``aersom_twin.params_file.load_params``), keyed by these field names."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    manipulator: ManipulatorParams = field(default_factory=ManipulatorParams)
    soft_arm: SoftArmParams = field(default_factory=SoftArmParams)
    flight_control: FlightControlParams = field(default_factory=FlightControlParams)
    arm_control: ArmControlParams = field(default_factory=ArmControlParams)
    mocap: MotionCaptureParams = field(default_factory=MotionCaptureParams)
    end_effector: EndEffectorParams = field(default_factory=EndEffectorParams)
    task: TaskParams = field(default_factory=TaskParams)
    battery: BatteryParams = field(default_factory=BatteryParams)
    sim: SimParams = field(default_factory=SimParams)
    sim_arm: SimArmParams = field(default_factory=SimArmParams)
    pneumatics: PneumaticsParams = field(default_factory=PneumaticsParams)
    depth_camera: DepthCameraParams = field(default_factory=DepthCameraParams)
    blade: BladeParams = field(default_factory=BladeParams)
    aero: AeroParams = field(default_factory=AeroParams)
    vibration: VibrationParams = field(default_factory=VibrationParams)


PAPER_ROBOT = RobotParams()

# Paper figures the twin is compared against (kept here so experiments and tests share them).
PAPER_WORKSPACE_MM = {"length_mm": 138.0, "width_mm": 158.0, "height_mm": 42.0}  # fig_forwardKin(c)

__all__ = [
    "GRAVITY_M_S2", "PAPER_ROBOT", "PAPER_WORKSPACE_MM", "RobotParams",
    "AeroParams", "ArmControlParams", "BatteryParams", "BladeParams", "DepthCameraParams", "EndEffectorParams",
    "FlightControlParams", "LayerStiffness", "ManipulatorParams", "MotionCaptureParams", "PneumaticsParams",
    "SimArmParams", "SimParams", "SoftArmParams", "TaskParams", "VehicleParams", "VibrationParams",
]
