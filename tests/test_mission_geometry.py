"""The plain-float rotation helpers of the recorded rows and the pose metrics (``rows._q``,
``pose_metrics._mat_f``, ``pose_metrics._rpy_of_rel``; kept for speed, and because replacing
them would change last bits of recorded data) agree with aersom_twin.geometry."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aersom_twin.geometry import matrix_from_quat, quat_from_matrix, rpy_from_matrix
from aersom_twin.mission.pose_metrics import _mat_f, _rpy_of_rel
from aersom_twin.mission.rows import _q

TOL = 1e-12
component = st.floats(-2.0, 2.0, allow_nan=False)
quat = st.tuples(component, component, component, component).filter(lambda q: math.sqrt(sum(x * x for x in q)) > 1e-3)


def _angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


@settings(max_examples=300, deadline=None)
@given(quat)
def test_mat_f_is_matrix_from_quat(q):
    np.testing.assert_allclose(np.reshape(_mat_f(q), (3, 3)), matrix_from_quat(np.array(q)), rtol=0, atol=TOL)


@settings(max_examples=300, deadline=None)
@given(quat)
def test_q_is_quat_from_matrix(q):
    R = matrix_from_quat(np.array(q))
    np.testing.assert_allclose(_q(R), quat_from_matrix(R), rtol=0, atol=TOL)


@settings(max_examples=300, deadline=None)
@given(quat, quat)
def test_rpy_of_rel_is_rpy_of_the_relative_rotation(q, q_d):
    R, R_d = matrix_from_quat(np.array(q)), matrix_from_quat(np.array(q_d))
    rel = R_d.T @ R
    # near gimbal lock pitch = asin(-m20) amplifies rounding (d pitch / d m20 -> inf): compare away from it
    if abs(rel[2, 0]) > 1.0 - 1e-6:
        return
    ours, ref = _rpy_of_rel(_mat_f(q), _mat_f(q_d)), rpy_from_matrix(rel)
    assert max(_angle_diff(a, b) for a, b in zip(ours, ref)) < TOL


def test_helpers_refuse_what_geometry_refuses():
    with pytest.raises(ValueError):
        _mat_f((0.0, 0.0, 0.0, 0.0))
    assert _rpy_of_rel(_mat_f((1.0, 0.0, 0.0, 0.0)), _mat_f((1.0, 0.0, 0.0, 0.0))) == [0.0, 0.0, 0.0]
    yaw90 = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    assert _rpy_of_rel(_mat_f(yaw90), _mat_f((1.0, 0.0, 0.0, 0.0)))[2] == pytest.approx(math.pi / 2, abs=TOL)


def _rowwise_pose_errors(states: list[dict], commands: list[dict]):
    """pose_errors row by row on _mat_f / _rpy_of_rel (what the array version must equal)."""
    cmd = {round(c["t_s"], 9): c for c in commands if c["p_IB_d"] is not None}
    t, e_p, e_a = [], [], []
    for s in states:
        c = cmd.get(round(s["t_s"], 9))
        if c is not None:
            t.append(s["t_s"])
            e_p.append([s["p_IB"][i] - c["p_IB_d"][i] for i in range(3)])
            e_a.append(_rpy_of_rel(_mat_f(s["q_IB"]), _mat_f(c["q_IB_d"])))
    return np.array(t), np.array(e_p), np.array(e_a)


def test_pose_errors_on_arrays_are_the_rowwise_floats():
    """The metric's array version, on a run's column store and on row dicts (a recording's), gives
    the very floats of the row-by-row helpers; rows without a reference and states without a command
    at their time are left out; a gimbal-locked relative attitude takes the yaw branch."""
    from aersom_twin.mission.pose_metrics import pose_errors
    from aersom_twin.mission.row_store import store_for

    rng = np.random.default_rng(3)
    states, commands = [], []
    for k in range(5000):  # over two chunks of the store
        q = rng.normal(size=4)
        states.append({"t_s": k * 0.005, "p_IB": rng.normal(size=3).tolist(), "q_IB": (q / np.linalg.norm(q)).tolist()})
        held = k % 7 != 3
        q_d = rng.normal(size=4)
        commands.append({"t_s": k * 0.005 if k % 11 else k * 0.005 + 0.0025,
                         "p_IB_d": rng.normal(size=3).tolist() if held else None,
                         "q_IB_d": (q_d / np.linalg.norm(q_d)).tolist() if held else None})
    half = math.sqrt(0.5)
    states[12]["q_IB"], commands[12]["q_IB_d"] = [half, 0.0, half, 0.0], [1.0, 0.0, 0.0, 0.0]  # pitch 90 deg
    ref = _rowwise_pose_errors(states, commands)
    locked = int(np.flatnonzero(ref[0] == states[12]["t_s"])[0])
    assert 3000 < len(ref[0]) < 5000 and ref[2][locked, 0] == 0.0 and ref[2][locked, 1] == pytest.approx(math.pi / 2)
    from_dicts = pose_errors(states, commands)
    full = {"v_IB_d": None, "rotor_speed_cmd_rad_s": [0.0] * 6, "eta_target_rad": 0.0, "phase_index": 0,
            "chamber_pressure_cmd_kpa": [0.0] * 3, "jam": False, "gripper_opening_m": 0.0, "spindle_speed_rad_s": 0.0,
            "arm_target_S0_m": None}
    store_c = store_for("/command", chunk_rows=2048)
    for c in commands:
        store_c.append({**full, **c})
    zeros3 = [0.0] * 3
    store_s = store_for("/state", chunk_rows=2048)
    for s in states:
        store_s.append({"v_IB": zeros3, "omega_B": zeros3, "rotor_speed_rad_s": [0.0] * 6, "eta_rad": 0.0,
                        "eta_rate_rad_s": 0.0, "chamber_length_m": zeros3, "chamber_pressure_kpa": zeros3,
                        "arc": [0.0] * 4, "p_IS1": zeros3, "q_IS1": [1.0, 0, 0, 0], "p_IE": zeros3,
                        "q_IE": [1.0, 0, 0, 0], "contact_force_I_n": zeros3, "external_wrench_B": [0.0] * 6,
                        "jammed": False, "gripper_opening_m": 0.0, "spindle_angle_rad": 0.0, "on_stand": False, **s})
    from_store = pose_errors(store_s, store_c)
    for got in (from_dicts, from_store):
        for a, b in zip(got, ref, strict=True):
            assert np.array_equal(a, b)
    with pytest.raises(ValueError):
        pose_errors([{**states[1], "q_IB": [0.0, 0.0, 0.0, 0.0]}], commands[1:2])
