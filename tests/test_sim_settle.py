"""A twin that starts hovering in air starts in steady air (``Twin.settle_in_air``): the flight
controller's observer converged on the wrench the air puts on the robot, as after a long takeoff,
not the air switched on at t = 0 against the paper's soft attitude gains (0.3 N m/rad)."""

import math

import numpy as np
import pytest

from aersom_twin.control.flight import FlightController, FlightControllerConfig
from aersom_twin.control.flight._estimator import WrenchEstimator
from aersom_twin.geometry import rpy_from_matrix
from aersom_twin.params import GRAVITY_M_S2, PAPER_ROBOT
from aersom_twin.sim import TwinConfig, build_twin

P0 = (0.0, 0.0, 1.5)


def _twin(aerodynamics: bool = True, settle: bool = True):
    """A hovering twin with the paper's flight controller and what ``settle_in_air`` found (None:
    nothing, or not asked)."""
    cfg = TwinConfig(robot=PAPER_ROBOT, p_IB0_m=P0, aerodynamics=aerodynamics)
    twin = build_twin(cfg, seed=3)  # no loop at build: build_twin has nothing to settle
    twin.set_loops(flight=FlightController(FlightControllerConfig.for_robot(PAPER_ROBOT)))
    return twin, (twin.settle_in_air() if settle else None)


def _fly(twin, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """(n,) tilt-or-yaw error in deg, (n, 3) the observer's torque estimate, at each 5 ms tick."""
    tilt, torque = [], []
    for _ in range(int(round(seconds / 0.005))):
        rpy = rpy_from_matrix(twin.step(0.005).vehicle.R_IB)
        tilt.append(math.degrees(float(np.max(np.abs(rpy)))))
        torque.append(twin.flight.estimator.wrench_B[3:])
    return np.array(tilt), np.array(torque)


def test_the_observer_starts_where_it_converges_and_the_start_transient_is_gone():
    settled, found = _twin()
    assert settled.time_s == 0.0
    F_I, tau_B = found.force_I_n, found.torque_B_nm
    assert settled.flight.estimator.pending_preset == (F_I.tolist(), tau_B.tolist())  # consumed by the first update
    assert np.max(np.abs(found.residual_hold)) < 0.01  # what the stand still held in the last round
    assert np.allclose(settled.omega, found.rotor_speed_rad_s)
    tilt, torque = _fly(settled, 5.0)
    mean_tau = torque.mean(0)
    assert 0.2 < np.linalg.norm(mean_tau) < 1.0  # the rotors' wake on the arm and the tool: tenths of a N m
    assert np.linalg.norm(tau_B - mean_tau) < 0.2 * np.linalg.norm(mean_tau)  # where the flight converges
    assert np.linalg.norm(F_I) < 1.5  # the wake's push down and the rest: a small force
    # the same start with the air switched on at t = 0: the observer climbs from zero and the
    # paper's soft attitude gains let the wake tip the robot meanwhile
    bare_tilt, bare_torque = _fly(_twin(settle=False)[0], 5.0)
    assert np.linalg.norm(bare_torque[0]) < 0.05
    assert bare_tilt[:600].mean() > 2.0 * tilt[:600].mean() and bare_tilt.max() > 10.0


def test_the_settled_start_is_seeded_and_leaves_vacuum_alone():
    (a, found_a), (b, found_b) = _twin(), _twin()
    assert a.flight.estimator.pending_preset == b.flight.estimator.pending_preset
    assert np.array_equal(found_a.torque_B_nm, found_b.torque_B_nm) and np.array_equal(a.omega, b.omega)
    vac, found = _twin(aerodynamics=False)
    assert found is None and vac.flight.estimator.pending_preset is None
    assert np.array_equal(vac.omega, vac.hover_rotor_speeds())


def test_settling_refuses_a_twin_already_flying():
    twin, _ = _twin()
    twin.step(0.01)
    with pytest.raises(RuntimeError, match="right after reset"):
        twin.settle_in_air()


def test_a_preset_observer_holds_its_estimate_at_rest():
    """At rest with the control wrench cancelling gravity minus the estimate, the momentum observer
    sees nothing new: a preset estimate stays, a fresh one stays at zero."""
    est = WrenchEstimator()
    m = est.config.mass_kg
    F, T = np.array([0.2, -0.3, 0.4]), np.array([0.05, 0.3, -0.1])
    est.preset(F, T)
    zero, eye = np.zeros(3), np.eye(3)

    def hold_at_rest() -> None:
        for _ in range(400):
            W_c = np.concatenate([[0.0, 0.0, m * GRAVITY_M_S2], zero]) - est.wrench_B
            est.update(0.005, zero, eye, zero, W_c, np.zeros(6))

    hold_at_rest()
    assert np.allclose(est.force_I, F) and np.allclose(est.wrench_B[3:], T)
    est.reset()
    assert est.pending_preset is None
    hold_at_rest()
    assert np.allclose(est.wrench_B, 0.0)
    with pytest.raises(ValueError, match="finite"):
        est.preset(np.array([np.nan, 0, 0]), zero)
