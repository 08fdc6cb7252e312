"""The records the compiled loops take by address (sim/_views.py): every field of the twin's and the air's
records comes back inside compiled code as the same memory with the same shape, strides and values, and a
field of the wrong kind is refused before anything runs."""

import copy
import pickle

import numpy as np
import pytest
from numba import njit

from aersom_twin.sim import TwinConfig, build_twin
from aersom_twin.sim import _aero_kernel as ak
from aersom_twin.sim import _kernels as k
from aersom_twin.sim._views import FLOAT, INT, pack


@njit
def _twin_record(t, f):
    return k.twin_views(t, f)


@njit
def _aero_record(t):
    return ak.aero_blocks_at(t)


def _same(name, got, want):
    if isinstance(want, np.ndarray):
        assert isinstance(got, np.ndarray), name
        assert got.ctypes.data == want.ctypes.data, f"{name}: another address"
        assert (got.dtype, got.shape, got.strides) == (want.dtype, want.shape, want.strides), name
        np.testing.assert_array_equal(got, want, err_msg=name)
    else:
        assert type(got) is type(want) and got == want, (name, got, want)


@pytest.mark.parametrize("arm", ["soft", "rigid"])
def test_every_field_of_the_twins_records_is_the_same_memory_inside_the_loop(arm):
    from aersom_twin.sim.model_config import ModelConfig

    twin = build_twin(TwinConfig(aerodynamics=True, model=ModelConfig(arm_type=arm)))
    twin.step(0.02)  # every array with values in it
    record = twin._record
    got = _twin_record(twin._table, twin._floats)
    assert got._fields == record._fields
    for name, g, w in zip(record._fields, got, record, strict=True):
        _same(name, g, w)
    # a write inside compiled code lands in the twin's own array
    @njit
    def bump(t, f):
        a = k.twin_views(t, f)
        a.omega[2] += 1.0
    before = twin.omega.copy()
    bump(twin._table, twin._floats)
    assert twin.omega[2] == before[2] + 1.0
    blocks = twin.aero._blocks
    for name, g, w in zip(blocks._fields, _aero_record(twin.aero.table), blocks, strict=True):
        _same(name, g, w)


def test_a_field_of_the_wrong_kind_is_refused_with_its_position():
    good = (1.5, 3, np.zeros(4), np.zeros((3, 3)))
    kinds = (FLOAT, INT, "f8c1", "f8c2")
    table, floats, kept = pack(good, kinds)
    assert floats[0] == 1.5 and table[1, 0] == 3 and len(kept) == 2
    with pytest.raises(TypeError, match="field 2 must be a f8c1 array, got float32 1-d C"):
        pack((1.5, 3, np.zeros(4, np.float32), np.zeros((3, 3))), kinds)
    with pytest.raises(TypeError, match="field 3 must be a f8c2 array, got float64 2-d strided"):
        pack((1.5, 3, np.zeros(4), np.zeros((3, 6))[:, ::2]), kinds)
    with pytest.raises(TypeError, match="field 2 must be a f8c1 array, got list"):
        pack((1.5, 3, [0.0] * 4, np.zeros((3, 3))), kinds)
    with pytest.raises(ValueError, match="a record of 4 fields got 3 values"):
        pack(good[:3], kinds)


def test_a_twin_cannot_be_copied_since_its_loop_holds_its_arrays_by_address():
    twin = build_twin(TwinConfig())
    for clone in (copy.copy, copy.deepcopy, pickle.dumps):
        with pytest.raises(TypeError, match="a Twin cannot be copied or pickled: build another"):
            clone(twin)


@pytest.mark.parametrize("arm", ["soft", "rigid"])
def test_a_state_holds_the_models_values_in_memory_of_its_own(arm):
    """``Twin.state`` gathers its arrays in one compiled call: each equals the MjData / plant value it
    stands for, R_IB is the free joint's quaternion as a matrix, and a state is not changed by the
    steps after it (its arrays share no memory with the twin or with the next state)."""
    from aersom_twin.geometry import matrix_from_quat
    from aersom_twin.sim.model_config import ModelConfig

    twin = build_twin(TwinConfig(model=ModelConfig(arm_type=arm), p_IB0_m=(0.0, 0.0, 5.0)))
    twin.set_command(rotor_speed_cmd_rad_s=twin.hover_rotor_speeds(), eta_target_rad=-0.3)
    twin.step(0.05)
    d, a = twin.data, twin.addr
    s = twin.state()
    q, v = a.q_free, a.d_free
    want = {
        "p_IB": d.qpos[q:q + 3], "v_IB": d.qvel[v:v + 3], "omega_B": d.qvel[v + 3:v + 6],
        "rotor_speed_rad_s": twin.omega, "chamber_pressure_kpa": twin.pneu.p_chamber_kpa,
        "p_IS1": d.site_xpos[a.site_tip], "R_IS1": d.site_xmat[a.site_tip].reshape(3, 3),
        "p_IE": d.site_xpos[a.site_ee], "R_IE": d.site_xmat[a.site_ee].reshape(3, 3),
        "external_wrench_B": twin.disturbances.ext_wrench_B, "chamber_length_m": twin.chamber_lengths_m(),
    }
    got = {name: getattr(s.vehicle if name in ("p_IB", "v_IB", "omega_B") else s, name) for name in want}
    for name, value in want.items():
        np.testing.assert_array_equal(got[name], value, err_msg=name)
        assert got[name].shape == value.shape, name
    np.testing.assert_allclose(s.vehicle.R_IB, matrix_from_quat(d.qpos[q + 3:q + 7]), atol=1e-15)
    assert (s.eta_rad, s.eta_rate_rad_s) == (float(d.qpos[a.q_rot]), float(d.qvel[a.d_rot]))
    if a.q_grip_left is not None:
        assert s.gripper_opening_m == float(d.qpos[a.q_grip_left] + d.qpos[a.q_grip_right])
    kept = {name: x.copy() for name, x in got.items()}
    twin.step(0.05)
    nxt = twin.state()
    for name, x in got.items():
        np.testing.assert_array_equal(x, kept[name], err_msg=f"{name} changed with the twin")
        assert not np.shares_memory(x, getattr(nxt.vehicle if name in ("p_IB", "v_IB", "omega_B") else nxt, name))
    assert not np.array_equal(nxt.vehicle.p_IB, s.vehicle.p_IB)


def test_a_gather_refuses_a_copy_or_a_piece_outside_its_array():
    from aersom_twin.sim._snapshot import QUAT_TO_MATRIX, Gather

    g = Gather()
    with pytest.raises(TypeError, match="contiguous float64"):
        g.add(np.zeros(4, np.float32), 0, 4)
    with pytest.raises(TypeError, match="contiguous float64"):
        g.add(np.zeros((4, 4))[:, 0], 0, 4)  # a strided column would be gathered from a copy
    with pytest.raises(ValueError, match=r"piece \[2, 6\) of an array of 4 values"):
        g.add(np.zeros(4), 2, 4)
    with pytest.raises(ValueError, match="piece"):
        g.add(np.zeros(4), 0, 3, QUAT_TO_MATRIX)
    src = np.arange(8.0)
    tail, quat = g.add(src, 5, 3), g.add(np.array([0.0, 1.0, 0.0, 0.0]), 0, 4, QUAT_TO_MATRIX)
    buf, ok = g.take()
    assert ok and buf[tail].tolist() == [5.0, 6.0, 7.0]
    np.testing.assert_array_equal(buf[quat].reshape(3, 3), np.diag([1.0, -1.0, -1.0]))  # 180 deg about x
    g.add(np.zeros(4), 0, 4, QUAT_TO_MATRIX)
    assert not g.take()[1]  # a zero quaternion: reported, its matrix NaN
