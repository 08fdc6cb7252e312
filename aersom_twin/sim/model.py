"""MjSpec model builder: the hexarotor, the rotary mechanism, the soft (or rigid) arm, the
end-effectors, the floor and the scene slot. Every element is named (Menagerie style) so the
Twin, the recorder and the dashboard address them by name.

Frames (docs/architecture.md): body ``vehicle`` is B; ``rotary`` is M (hinge about y_B at p_BM);
``arm_base`` is S0 (z_S0 = x_M); site ``arm_tip`` is S1; site ``ee`` is E. ``addresses.ModelAddresses``
resolves those names to the compiled model's indices once, for the twin's hot path.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from aersom_twin.arm import T_MS0
from aersom_twin.geometry import quat_from_matrix
from aersom_twin.params import (
    GRAVITY_M_S2,
    PAPER_ROBOT,
    EndEffectorParams,
    RobotParams,
)
from aersom_twin.sim.model_config import ARM_TYPES, END_EFFECTORS, ModelConfig
from aersom_twin.sim.scene import add_scene_objects
from aersom_twin.vehicle import rotor_geometry

# collision bits: robot geoms (type 2) hit world/scene (type 1) but never each other
_ROBOT = dict(contype=2, conaffinity=0)
_WORLD = dict(contype=1, conaffinity=3)
_VISUAL = dict(contype=0, conaffinity=0, group=1)

BASE_PLATE_MASS_KG = 1e-3  # part of the arm's 151 g
ROTOR_PROP_RADIUS_M = 0.216  # 17 in propeller (System Overview: T-MOTOR 17 in props)


def _quat(R: np.ndarray) -> list[float]:
    return [float(v) for v in quat_from_matrix(R)]


def _zaxis_quat(d: np.ndarray) -> list[float]:
    """Quaternion turning z onto direction d (for capsules/cylinders by fromto-free placement)."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ d)
    if c > 1 - 1e-12:
        return [1.0, 0.0, 0.0, 0.0]
    if c < -1 + 1e-12:
        return [0.0, 1.0, 0.0, 0.0]
    ax = np.cross(z, d)
    ax /= np.linalg.norm(ax)
    a = math.acos(c)
    return [math.cos(a / 2), *(math.sin(a / 2) * ax)]


def ee_mass_kg(end_effector: str, p: EndEffectorParams = PAPER_ROBOT.end_effector) -> float:
    return {
        "none": 1e-4,
        "gripper": p.gripper_mass_kg,
        "camera": p.camera_probe_mass_kg,
        "bolt": p.bolt_installer_mass_kg,
    }[end_effector]


EE_LENGTH_M = {"none": 0.0, "gripper": 0.07, "camera": 0.06, "bolt": 0.08}  # assumed tool lengths along z_S1


def _geom(body, name: str, gtype, size, pos=(0, 0, 0), quat=None, rgba=(0.6, 0.6, 0.6, 1), coll=None, **kw):
    g = body.add_geom(name=name, type=gtype, size=list(size) + [0.0] * (3 - len(size)), pos=list(pos), rgba=list(rgba))
    if quat is not None:
        g.quat = list(quat)
    for k, v in (coll or _VISUAL).items():
        setattr(g, k, v)
    for k, v in kw.items():
        setattr(g, k, v)
    return g


def _inertial(body, mass: float, diag: tuple[float, float, float], ipos=(0.0, 0.0, 0.0)) -> None:
    body.mass = float(mass)
    body.inertia = [float(v) for v in diag]
    body.ipos = [float(v) for v in ipos]
    body.explicitinertial = True


def build_spec(config: ModelConfig = ModelConfig(), robot: RobotParams = PAPER_ROBOT) -> mujoco.MjSpec:
    """The full robot plus floor and scene as an MjSpec (compile with ``spec.compile()``); what
    ``config`` leaves None comes from ``robot``."""
    config = config.resolve(robot)
    vp, mp, ap, sp, ep = config.vehicle, config.manipulator, config.soft_arm, config.sim_arm, config.end_effector_params
    spec = mujoco.MjSpec()
    spec.modelname = "aersom"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = 1.0 / config.physics_rate_hz
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -GRAVITY_M_S2 if config.gravity else 0.0]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.stat.extent = 2.0
    spec.stat.center = [0.0, 0.0, 0.5]

    world = spec.worldbody
    world.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    _geom(world, "floor", mujoco.mjtGeom.mjGEOM_PLANE, (10.0, 10.0, 0.05), rgba=(0.35, 0.38, 0.4, 1), coll=_WORLD)

    # ---------------- vehicle (B) ----------------
    m_ee = ee_mass_kg(config.end_effector, ep)
    veh = world.add_body(name="vehicle", pos=[0, 0, 0.5])
    veh.add_freejoint(name="vehicle_free")
    _inertial(veh, vp.total_mass_kg - mp.mass_kg, vp.inertia_B_kgm2)
    veh.add_site(name="vehicle_origin", size=[0.01, 0, 0])
    _geom(veh, "vehicle_hub", mujoco.mjtGeom.mjGEOM_CYLINDER, (0.14, 0.04), rgba=(0.15, 0.15, 0.17, 1), coll=_ROBOT)
    _geom(
        veh, "vehicle_battery", mujoco.mjtGeom.mjGEOM_BOX, (0.09, 0.05, 0.03), pos=(0, 0, 0.07), rgba=(0.2, 0.3, 0.6, 1)
    )
    rg = rotor_geometry(vp)
    for j in range(6):
        p = rg.p_BR[j]
        arm_dir = np.array([p[0], p[1], 0.0])
        L = float(np.linalg.norm(arm_dir))
        _geom(
            veh, f"vehicle_arm{j + 1}", mujoco.mjtGeom.mjGEOM_CYLINDER, (0.012, L / 2 - 0.07),
            pos=tuple(arm_dir / 2 + arm_dir / L * 0.035), quat=_zaxis_quat(arm_dir), rgba=(0.1, 0.1, 0.1, 1),
        )
        veh.add_site(name=f"rotor{j + 1}", pos=[float(v) for v in p], quat=_quat(rg.R_BR[j]), size=[0.02, 0, 0])
        _geom(
            veh, f"rotor{j + 1}_motor", mujoco.mjtGeom.mjGEOM_CYLINDER, (0.032, 0.02),
            pos=tuple(p - 0.02 * rg.z_B[j]), quat=_quat(rg.R_BR[j]), rgba=(0.7, 0.1, 0.1, 1), coll=_ROBOT,
        )
        _geom(
            veh, f"rotor{j + 1}_prop", mujoco.mjtGeom.mjGEOM_CYLINDER, (ROTOR_PROP_RADIUS_M, 0.003),
            pos=tuple(p + 0.01 * rg.z_B[j]), quat=_quat(rg.R_BR[j]), rgba=(0.8, 0.8, 0.8, 0.35),
        )
    # landing gear: two legs per side and a skid at the foot height (robust flight wire attaches at a foot)
    fx, fy, fz = vp.landing_gear_foot_B_m
    for side, sy in (("left", fy), ("right", -fy)):
        for k, sx in enumerate((0.18, -0.18)):
            top = np.array([sx * 0.5, sy * 0.35, -0.04])
            bot = np.array([sx, sy, fz])
            _geom(
                veh,
                f"gear_{side}_leg{k + 1}",
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                (0.008, float(np.linalg.norm(bot - top) / 2)),
                pos=tuple((top + bot) / 2),
                quat=_zaxis_quat(bot - top),
                rgba=(0.2, 0.2, 0.2, 1),
            )
        _geom(
            veh,
            f"gear_{side}_skid",
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            (0.012, 0.25),
            pos=(fx, sy, fz),
            quat=_zaxis_quat(np.array([1.0, 0, 0])),
            rgba=(0.2, 0.2, 0.2, 1),
            coll=_ROBOT,
            friction=[0.8, 0.005, 0.0001],
        )
        veh.add_site(name=f"gear_{side}_foot", pos=[fx, sy, fz], size=[0.01, 0, 0])

    # ---------------- rotary mechanism (M) ----------------
    rot = veh.add_body(name="rotary", pos=[float(v) for v in mp.p_BM_m])
    rot.add_joint(
        name="rotary_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 1, 0],
        range=[-math.radians(mp.angle_limit_deg), math.radians(mp.angle_limit_deg)],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=sp.rotary_damping_Nms_rad,
        armature=sp.rotary_armature_kgm2,  # gear friction: actuator rotary_gear_friction
    )
    # The rotating assembly totals m_m with CoM at com_M_m (straight arm, as W_m assumes); the
    # arm chain and the tool are separate bodies, the rest (gear, link, plates) is this body.
    T_ms0 = T_MS0(mp)
    x_arm_com = float(T_ms0[0, 3]) + ap.length_m / 2
    x_ee_com = float(T_ms0[0, 3]) + ap.length_m + EE_LENGTH_M[config.end_effector] / 2
    m_rest = mp.mass_kg - ap.mass_kg - m_ee
    if m_rest <= 0:
        raise ValueError("manipulator mass must exceed arm + end-effector mass")
    com = np.asarray(mp.com_M_m, float)
    x_rest = (mp.mass_kg * com[0] - ap.mass_kg * x_arm_com - m_ee * x_ee_com) / m_rest
    # J_m about the assembly CoM minus the point-mass contributions of the arm and tool
    J = np.array(mp.inertia_kgm2, float)
    for m, x in ((ap.mass_kg, x_arm_com), (m_ee, x_ee_com), (m_rest, x_rest)):
        d = x - com[0]
        J -= np.array([0.0, m * d * d, m * d * d])  # parallel axis about y_M and z_M
    J = np.maximum(J, 1e-3)
    _inertial(rot, m_rest, tuple(J), ipos=(x_rest, com[1], com[2]))
    _geom(
        rot,
        "rotary_gear",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (0.06, 0.02),
        quat=_zaxis_quat(np.array([0, 1.0, 0])),
        rgba=(0.75, 0.6, 0.2, 1),
    )
    link_len = float(T_ms0[0, 3])
    _geom(
        rot,
        "rotary_link",
        mujoco.mjtGeom.mjGEOM_BOX,
        (link_len / 2, 0.02, 0.015),
        pos=(link_len / 2, 0, 0),
        rgba=(0.3, 0.3, 0.35, 1),
        coll=_ROBOT,
    )
    rot.add_site(name="rotary_origin", size=[0.01, 0, 0])

    # ---------------- soft arm (S0 .. S1) ----------------
    base = rot.add_body(name="arm_base", pos=[float(v) for v in T_ms0[:3, 3]], quat=_quat(T_ms0[:3, :3]))
    _inertial(base, BASE_PLATE_MASS_KG, (1e-7, 1e-7, 1e-7))
    base.add_site(name="arm_base", size=[0.01, 0, 0])
    _geom(
        base,
        "arm_base_plate",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (ap.diameter_m / 2 + 0.004, 0.004),
        pos=(0, 0, -0.004),
        rgba=(0.2, 0.2, 0.2, 1),
    )
    h = ap.chamber_radius_h_m
    betas = ap.chamber_angles_rad
    r_arm = ap.diameter_m / 2
    if config.arm_type == "soft":
        n = ap.n_holders
        pitch = ap.length_m / n
        m_seg = (ap.mass_kg - BASE_PLATE_MASS_KG) / n
        Ixx = m_seg * (3 * r_arm**2 + pitch**2) / 12
        Izz = m_seg * r_arm**2 / 2
        # joints at the holders' mid-planes (midpoint rule: the polygon through them follows a
        # constant-curvature arc to O(pitch^2)); a half-pitch stub at the base and at the tip
        _geom(base, "arm_base_stub", mujoco.mjtGeom.mjGEOM_CYLINDER, (r_arm, pitch / 4 * 0.92), pos=(0, 0, pitch / 4),
              rgba=(0.9, 0.6, 0.3, 0.9), coll=_ROBOT)
        for i, b in enumerate(betas):
            base.add_site(name=f"arm_base_ch{i + 1}", pos=[h * math.cos(b), h * math.sin(b), 0.0], size=[0.002, 0, 0])
        parent = base
        for k in range(n):
            last = k == n - 1
            seg_len = pitch / 2 if last else pitch
            seg = parent.add_body(name=f"arm_seg{k}", pos=[0, 0, pitch / 2 if k == 0 else pitch])
            _inertial(seg, m_seg, (Ixx, Ixx, Izz), ipos=(0, 0, seg_len / 2))
            for ax, nm in (([1, 0, 0], "bend_x"), ([0, 1, 0], "bend_y")):
                seg.add_joint(
                    name=f"arm_seg{k}_{nm}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=ax,
                    armature=sp.bend_armature_kgm2, range=[-sp.bend_limit_rad, sp.bend_limit_rad],
                    limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                )
            seg.add_joint(
                name=f"arm_seg{k}_axial", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1],
                armature=sp.axial_armature_kg, range=[-sp.axial_limit_m, 0.1 * sp.axial_limit_m],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            )
            _geom(
                seg,
                f"arm_seg{k}_shell",
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                (r_arm, seg_len / 2 * 0.92),
                pos=(0, 0, seg_len / 2),
                rgba=(0.93, 0.55, 0.2, 0.9) if k % 2 == 0 else (0.9, 0.6, 0.3, 0.9),
                coll=_ROBOT,
                friction=[0.6, 0.005, 0.0001],
            )
            for i, b in enumerate(betas):
                seg.add_site(
                    name=f"arm_seg{k}_ch{i + 1}", pos=[h * math.cos(b), h * math.sin(b), 0.0], size=[0.002, 0, 0]
                )
            parent = seg
        tip_body = parent
        tip_z = pitch / 2
        for i, b in enumerate(betas):
            tip_body.add_site(
                name=f"arm_tip_ch{i + 1}", pos=[h * math.cos(b), h * math.sin(b), tip_z], size=[0.002, 0, 0]
            )
        for i in range(3):
            t = spec.add_tendon(name=f"chamber{i + 1}", rgba=[0.1, 0.4, 0.9, 1], width=0.0015)
            t.wrap_site(f"arm_base_ch{i + 1}")
            for k in range(n):
                t.wrap_site(f"arm_seg{k}_ch{i + 1}")
            t.wrap_site(f"arm_tip_ch{i + 1}")
    else:
        seg = base.add_body(name="arm_rigid", pos=[0, 0, 0])
        _inertial(
            seg,
            ap.mass_kg - BASE_PLATE_MASS_KG,
            (ap.mass_kg * (3 * r_arm**2 + ap.length_m**2) / 12,) * 2 + (ap.mass_kg * r_arm**2 / 2,),
            ipos=(0, 0, ap.length_m / 2),
        )
        _geom(
            seg,
            "arm_rigid_shell",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (r_arm * 0.6, ap.length_m / 2),
            pos=(0, 0, ap.length_m / 2),
            rgba=(0.4, 0.4, 0.45, 1),
            coll=_ROBOT,
        )
        tip_body, tip_z = seg, ap.length_m
    tip_body.add_site(name="arm_tip", pos=[0, 0, tip_z], size=[0.006, 0, 0])

    # ---------------- end-effector (E) ----------------
    ee = tip_body.add_body(name="ee_mount", pos=[0, 0, tip_z])
    L_ee = EE_LENGTH_M[config.end_effector]
    if config.end_effector == "none":
        _inertial(ee, m_ee, (1e-8, 1e-8, 1e-8))
    else:
        f_mount = 1.0 if config.end_effector == "camera" else 0.7  # the rest is in fingers / spindle
        _inertial(ee, m_ee * f_mount, (m_ee * f_mount * 4e-4,) * 3, ipos=(0, 0, L_ee / 3))
        _geom(
            ee,
            "ee_bracket",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (0.028, 0.008),
            pos=(0, 0, 0.008),
            rgba=(0.25, 0.25, 0.3, 1),
            coll=_ROBOT,
        )
    if config.end_effector == "gripper":
        _geom(
            ee,
            "gripper_palm",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.035, 0.012, 0.01),
            pos=(0, 0, 0.026),
            rgba=(0.3, 0.3, 0.3, 1),
            coll=_ROBOT,
        )
        half = ep.gripper_opening_max_m / 2
        for side, s in (("left", 1.0), ("right", -1.0)):
            f = ee.add_body(name=f"gripper_finger_{side}", pos=[0, 0, 0.036])
            _inertial(f, m_ee * 0.15, (2e-6, 2e-6, 2e-6), ipos=(s * 0.02, 0, 0.02))
            # the mechanical stop lies past the servo's travel: an open gripper does not sit on its stop
            f.add_joint(name=f"gripper_finger_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[s, 0, 0],
                        range=[0.0, half + sp.gripper_stop_beyond_travel_m],
                        limited=mujoco.mjtLimited.mjLIMITED_TRUE, armature=0.01,
                        damping=sp.gripper_finger_damping_Ns_m + sp.gripper_sync_damping_Ns_m)  # see gripper_sync
            # finger inner face at x = s*(joint + 0.003) when joint = half the opening
            _geom(
                f,
                f"gripper_finger_{side}_pad",
                mujoco.mjtGeom.mjGEOM_BOX,
                (0.004, 0.012, 0.022),
                pos=(s * 0.004, 0, 0.022),
                rgba=(0.85, 0.85, 0.9, 1),
                coll=_ROBOT,
                friction=[1.2, 0.01, 0.0001],
            )
        # one servo drives both fingers through a rack and pinion: the servo acts on their mean
        # (half the opening) and the gear train is a stiff spring-damper between them (a passive
        # tendon, no constraint row: free flight then solves no constraints at all)
        # The sync damping b (J = [1, -1]) spans two branches, so implicitfast integrates it explicitly
        # (MuJoCo >= 4.2; 4.1 took its diagonal implicitly), which diverges here (h b J M^-1 J' ~ 3 > 2).
        # The same damping matrix b J'J = diag(b) + b/2 J'J (sync) - 2b J_h'J_h (half opening, J_h =
        # [1/2, 1/2]): diag(b) joins the finger joints' implicit damping, the rest (zero diagonal) is
        # explicit and stable; this is the step MuJoCo 4.1 took with b on the sync tendon.
        b_sync = sp.gripper_sync_damping_Ns_m
        half_opening = spec.add_tendon(name="gripper_half_opening", damping=-2.0 * b_sync)
        sync = spec.add_tendon(name="gripper_sync", stiffness=sp.gripper_sync_stiffness_N_m, damping=0.5 * b_sync)
        sync.springlength = [0.0, 0.0]
        for side, c in (("left", 1.0), ("right", -1.0)):
            half_opening.wrap_joint(f"gripper_finger_{side}", 0.5)
            sync.wrap_joint(f"gripper_finger_{side}", c)
        ee.add_site(name="ee", pos=[0, 0, 0.06], size=[0.005, 0, 0])
    elif config.end_effector == "camera":
        _geom(
            ee,
            "camera_probe_body",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.02, 0.02, 0.02),
            pos=(0, 0, 0.036),
            rgba=(0.1, 0.1, 0.1, 1),
            coll=_ROBOT,
        )
        _geom(
            ee,
            "camera_probe_lens",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (0.008, 0.006),
            pos=(0, 0, 0.06),
            rgba=(0.05, 0.05, 0.3, 1),
        )
        # MuJoCo cameras look along -z: turn 180 deg about x so it looks along +z_S1 (out of the tool)
        ee.add_camera(name="probe_camera", pos=[0, 0, 0.066], quat=[0, 1, 0, 0], fovy=60.0)
        ee.add_site(name="ee", pos=[0, 0, 0.066], size=[0.005, 0, 0])
    elif config.end_effector == "bolt":
        _geom(
            ee,
            "bolt_motor",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.017, 0.012, 0.017),
            pos=(0, 0, 0.033),
            rgba=(0.1, 0.1, 0.1, 1),
            coll=_ROBOT,
        )
        sp_body = ee.add_body(name="bolt_spindle", pos=[0, 0, 0.05])
        _inertial(sp_body, m_ee * 0.3, (2e-5, 2e-5, 1e-5), ipos=(0, 0, 0.015))
        sp_body.add_joint(
            name="bolt_spindle", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], damping=0.002, armature=1e-4
        )
        _geom(
            sp_body,
            "bolt_socket",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (0.016, 0.015),
            pos=(0, 0, 0.015),
            rgba=(0.6, 0.6, 0.65, 1),
            coll=_ROBOT,
        )
        _geom(
            sp_body,
            "bolt_socket_mark",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.004, 0.017, 0.002),
            pos=(0, 0, 0.031),
            rgba=(0.9, 0.1, 0.1, 1),
        )
        sp_body.add_site(name="ee", pos=[0, 0, 0.03], size=[0.005, 0, 0])
    else:
        ee.add_site(name="ee", pos=[0, 0, 0], size=[0.005, 0, 0])

    # ---------------- actuators ----------------
    cF, cT = vp.thrust_coeff_N_s2, vp.torque_coeff_Nm_s2
    for j in range(6):
        a = spec.add_actuator(name=f"rotor{j + 1}_thrust", target=f"rotor{j + 1}", trntype=mujoco.mjtTrn.mjTRN_SITE)
        a.gear = [0, 0, 1.0, 0, 0, float(rg.spin[j]) * cT / cF]  # thrust along z_Rj, reaction torque Eq.FlightDyn.6
        a.ctrlrange = [0.0, 2.0 * cF * vp.rotor_speed_sq_max]  # room for the thrust factors and speed noise in air
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    a = spec.add_actuator(name="rotary_servo", target="rotary_hinge", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.gear = [mp.gear_ratio, 0, 0, 0, 0, 0]  # servo torque through the 1:5 gear
    a.ctrlrange = [-mp.servo_stall_torque_Nm, mp.servo_stall_torque_Nm]
    a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    # Coulomb friction of the gear and bearings, computed by the plant (sim/servo.py) instead of a
    # frictionloss constraint row, so free flight solves no constraints
    a = spec.add_actuator(name="rotary_gear_friction", target="rotary_hinge", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.ctrlrange = [-sp.rotary_friction_Nm, sp.rotary_friction_Nm]
    a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if config.arm_type == "soft":
        for i in range(3):
            a = spec.add_actuator(
                name=f"chamber{i + 1}_force", target=f"chamber{i + 1}", trntype=mujoco.mjtTrn.mjTRN_TENDON
            )
            a.ctrlrange = [-sp.chamber_force_max_n * 1.5, 0.0]  # pull only (vacuum shortens the bellows)
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if config.end_effector == "gripper":
        a = spec.add_actuator(name="gripper_servo", target="gripper_half_opening", trntype=mujoco.mjtTrn.mjTRN_TENDON)
        a.set_to_position(kp=sp.gripper_kp_N_m)
        a.ctrlrange = [0.0, ep.gripper_opening_max_m / 2]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-sp.gripper_force_max_n, sp.gripper_force_max_n]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if config.end_effector == "bolt":
        a = spec.add_actuator(name="bolt_spindle_drive", target="bolt_spindle", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_velocity(kv=sp.spindle_kv_Nms_rad)
        a.ctrlrange = [-ep.spindle_speed_rad_s, ep.spindle_speed_rad_s]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-ep.spindle_stall_torque_Nm, ep.spindle_stall_torque_Nm]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE

    # test stand: a weld of the vehicle to the world, switched at run time (eq_active)
    spec.add_equality(name="test_stand", type=mujoco.mjtEq.mjEQ_WELD, name1="vehicle", objtype=mujoco.mjtObj.mjOBJ_BODY,
                      active=False, solref=[0.005, 1.0])
    add_scene_objects(spec, config.scene, _WORLD)
    return spec


def build_model(config: ModelConfig = ModelConfig(), robot: RobotParams = PAPER_ROBOT) -> mujoco.MjModel:
    return build_spec(config, robot).compile()


__all__ = ["ARM_TYPES", "EE_LENGTH_M", "END_EFFECTORS", "ModelConfig", "build_model", "build_spec", "ee_mass_kg"]
