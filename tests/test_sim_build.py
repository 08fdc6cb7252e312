"""build_twin and the robot's parameters as values: what a RobotParams says is what the twin
builds and simulates."""

import math
from dataclasses import replace

import numpy as np
import pytest

from aersom_twin.params import GRAVITY_M_S2, PAPER_ROBOT
from aersom_twin.sim import ModelAddresses, ModelConfig, Twin, TwinConfig, build_model, build_twin


def test_build_twin_is_construct_then_reset_to_hover():
    cfg = TwinConfig(p_IB0_m=(0.2, -0.1, 1.6), yaw0_rad=0.4)
    built = build_twin(cfg, seed=7)
    by_hand = Twin(cfg)
    by_hand.reset(7, rotor_speed_rad_s=by_hand.hover_rotor_speeds())
    assert np.array_equal(built.omega, by_hand.omega) and np.all(built.omega > 300.0)
    for tw in (built, by_hand):
        tw.set_command(rotor_speed_cmd_rad_s=tw.omega.copy())
        tw.step(0.3)
    assert np.array_equal(built.data.qpos, by_hand.data.qpos)
    assert np.array_equal(built.sensors().mocap.p_IB, by_hand.sensors().mocap.p_IB)
    # the allocated hover holds the robot: it barely moves in 0.3 s open loop
    assert np.linalg.norm(built.state().vehicle.p_IB - np.array(cfg.p_IB0_m)) < 0.01
    on_stand = build_twin(TwinConfig(on_stand=True), hover=False, jammed=False)
    assert np.all(on_stand.omega == 0.0) and not on_stand.state().jammed and on_stand.on_stand


def test_the_robot_given_is_the_robot_built():
    heavy = replace(PAPER_ROBOT, vehicle=replace(PAPER_ROBOT.vehicle, total_mass_kg=10.0),
                    mocap=replace(PAPER_ROBOT.mocap, latency_s=0.03),
                    sim=replace(PAPER_ROBOT.sim, physics_rate_hz=500.0))
    tw = build_twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5)), robot=heavy)
    veh = tw.addr.vehicle
    assert tw.model.body_subtreemass[veh] == pytest.approx(10.0, abs=1e-9)
    assert tw.dt == pytest.approx(0.002) and tw.config.model.physics_rate_hz == 500.0
    assert tw.robot.mocap.latency_s == 0.03 and tw.mocap.params.latency_s == 0.03
    # hover thrust carries the heavier robot: sum of rotor forces along z_I equals its weight
    w_sq = tw.omega**2
    F_B = tw.alloc.wrench(w_sq)[:3]
    assert F_B[2] == pytest.approx(10.0 * GRAVITY_M_S2, rel=1e-9)
    paper = build_twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5)))
    assert np.all(tw.omega > paper.omega)  # 10 kg against 8.875 kg
    # a section set on the model config overrides the robot's, and the resolved robot says so
    light_arm = replace(PAPER_ROBOT.soft_arm, mass_kg=0.1)
    cfg = TwinConfig(robot=heavy, model=ModelConfig(soft_arm=light_arm)).resolve()
    assert cfg.robot.soft_arm == light_arm and cfg.robot.vehicle.total_mass_kg == 10.0
    assert cfg.resolve() == cfg  # resolving again changes nothing
    m = build_model(ModelConfig(soft_arm=light_arm), heavy)
    seg = [m.body(f"arm_seg{k}").id for k in range(PAPER_ROBOT.soft_arm.n_holders)]
    assert float(np.sum(m.body_mass[seg])) == pytest.approx(0.1 - 1e-3, abs=1e-9)  # minus the base plate


def test_model_addresses_name_what_the_builder_made():
    soft = ModelAddresses.of(build_model(ModelConfig(end_effector="gripper")))
    rigid = ModelAddresses.of(build_model(ModelConfig(end_effector="bolt", arm_type="rigid")))
    assert soft.act_rotor == slice(0, 6, 1) and soft.act_chamber.stop - soft.act_chamber.start == 3
    assert soft.q_grip_left is not None and soft.q_spindle is None and soft.act_spindle is None
    assert rigid.act_chamber is None and rigid.ten_chamber is None and rigid.q_spindle is not None
    assert soft.q_free == 0 and soft.d_free == 0 and soft.q_rot == 7  # the free joint first, then the rotary hinge
    assert soft.arm_base not in soft.ee_bodies and len(soft.ee_bodies) == 3  # mount and two fingers


def test_stiffening_layer_state_for_the_compiled_loop():
    from aersom_twin.sim import _kernels as K

    tw = Twin(TwinConfig(on_stand=True, model=ModelConfig(end_effector="none")))
    tw.reset(0, jammed=False)
    mode, kf, qc = tw.layer.kernel_state()
    assert mode == K.LAYER_UNJAMMED and qc == PAPER_ROBOT.sim_arm.unjammed.hardening_rad
    tw.set_command(jam=True)
    tw.step(0.5)  # the layer pressure crosses the jam threshold on its way to the pump's vacuum
    mode, kf, qc = tw.layer.kernel_state()
    assert mode == K.LAYER_JAMMED and qc == PAPER_ROBOT.sim_arm.jammed.hardening_rad
    assert kf == min(PAPER_ROBOT.sim_arm.unjammed.bend_straight_Nm_rad, *tw.layer.kernel_arrays(tw.data.qpos).k_xy)
    tw.set_stiffening_layer(False)
    assert tw.layer.kernel_state()[0] == K.LAYER_NO_SLEEVE
    arrays = tw.layer.kernel_arrays(tw.data.qpos)
    assert np.shares_memory(arrays.q_xy, tw.data.qpos) and np.shares_memory(arrays.stiff_xy, tw.model.jnt_stiffness)
    assert math.isfinite(qc)


def test_the_gripper_damping_matrix_is_the_rack_and_pinion():
    """However the gripper's damping is laid out over its joints and tendons (the diagonal on the
    finger joints, for MuJoCo's implicit step), the damping matrix on the two fingers is the
    fingers' own plus the gear train's, b_sync J'J with J = [1, -1] between them."""
    import mujoco

    model = build_model(ModelConfig(end_effector="gripper"))
    fingers = [model.joint(f"gripper_finger_{s}").dofadr[0] for s in ("left", "right")]
    D = np.diag(model.dof_damping[fingers])
    for t in range(model.ntendon):
        J = np.zeros(2)
        for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t]):
            if model.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:  # the chambers' spatial tendons
                continue
            dof = model.jnt_dofadr[model.wrap_objid[w]]
            if dof in fingers:
                J[fingers.index(dof)] += model.wrap_prm[w]
        D += model.tendon_damping[t] * np.outer(J, J)
    sp = PAPER_ROBOT.sim_arm
    b_f, b_s = sp.gripper_finger_damping_Ns_m, sp.gripper_sync_damping_Ns_m
    np.testing.assert_allclose(D, [[b_f + b_s, -b_s], [-b_s, b_f + b_s]], rtol=1e-12)
    assert np.all(model.dof_damping[fingers] == b_f + b_s)  # the diagonal where the step is implicit
