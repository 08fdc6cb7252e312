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
