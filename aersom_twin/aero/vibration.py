"""Rotor vibration and speed noise (compiled), with the Python helpers that size them.

* Imbalance: a residual unbalance U = m e (kg m) on each propeller pulls the hub with U omega^2 in the
  disc plane, rotating with the rotor: once per revolution. Its direction at rotor angle phi is
  cos(phi) x_ref + sin(phi) y_ref, x_ref the body x axis projected on the disc, y_ref = z x x_ref.
* Blade pass: the thrust carries a ripple 1 + a cos(N_b phi) (N_b blades).
* Motor-speed noise: multiplicative first-order Gauss-Markov n_j on omega (omega (1 + n_j)), discretised
  exactly: n <- a n + sigma sqrt(1 - a^2) N(0, 1), a = exp(-dt / tau).

Rotor angles advance with ``rotor_phase_step``: the rotor turns about -spin z (Eq.FlightDyn.6: spin is the
sign of the reaction torque). Initial phases come from the run's ``numpy.random.Generator``
(``initial_rotor_phases``), so the same seed gives the same vibration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aersom_twin.aero.coefficients import _JIT
from aersom_twin.params import PAPER_ROBOT, RobotParams

_TWO_PI = 2.0 * math.pi


@njit(**_JIT)
def disc_reference_axes(z, x_B, y_B, x_out, y_out):
    """Body-fixed in-plane axes of a rotor disc: x_out = x_B projected on the disc of unit axis ``z`` (3,)
    and normalised (y_B if x_B is nearly along z), y_out = z x x_out. All (3,) in I."""
    c = x_B[0] * z[0] + x_B[1] * z[1] + x_B[2] * z[2]
    a0, a1, a2 = x_B[0] - c * z[0], x_B[1] - c * z[1], x_B[2] - c * z[2]
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if n < 1e-6:
        c = y_B[0] * z[0] + y_B[1] * z[1] + y_B[2] * z[2]
        a0, a1, a2 = y_B[0] - c * z[0], y_B[1] - c * z[1], y_B[2] - c * z[2]
        n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    x_out[0], x_out[1], x_out[2] = a0 / n, a1 / n, a2 / n
    y_out[0] = z[1] * x_out[2] - z[2] * x_out[1]
    y_out[1] = z[2] * x_out[0] - z[0] * x_out[2]
    y_out[2] = z[0] * x_out[1] - z[1] * x_out[0]


@njit(**_JIT)
def imbalance_force(unbalance_kg_m, omega_rad_s, phi_rad, x_ref, y_ref, out):
    """Once-per-revolution unbalance force U omega^2 (N, in I) at rotor angle ``phi_rad`` into ``out`` (3,);
    ``x_ref``, ``y_ref`` (3,) the disc axes in I (``disc_reference_axes``)."""
    imbalance_force_cs(unbalance_kg_m, omega_rad_s, math.cos(phi_rad), math.sin(phi_rad), x_ref, y_ref, out)


@njit(**_JIT)
def imbalance_force_cs(unbalance_kg_m, omega_rad_s, cos_phi, sin_phi, x_ref, y_ref, out):
    """``imbalance_force`` given cos and sin of the rotor angle (a caller needing both laws computes them once)."""
    f = unbalance_kg_m * omega_rad_s * omega_rad_s
    for i in range(3):
        out[i] = f * (cos_phi * x_ref[i] + sin_phi * y_ref[i])


@njit(**_JIT)
def blade_pass_factor(ripple, blades, phi_rad):
    """Thrust multiplier 1 + ripple cos(blades phi) of the blade-pass ripple."""
    return blade_pass_factor_cos(ripple, blades, math.cos(phi_rad))


@njit(**_JIT)
def blade_pass_factor_cos(ripple, blades, cos_phi):
    """``blade_pass_factor`` given cos(phi): cos(N phi) is the Chebyshev polynomial T_N(cos phi), by its
    recurrence T_(k+1) = 2 c T_k - T_(k-1) (exact in real arithmetic; ~1e-16 apart in floats)."""
    n = int(blades)
    if n == 0:
        return 1.0 + ripple
    t_prev, t_k = 1.0, cos_phi
    for _ in range(n - 1):
        t_prev, t_k = t_k, 2.0 * cos_phi * t_k - t_prev
    return 1.0 + ripple * t_k


@njit(**_JIT)
def rotor_phase_step(phi_rad, omega_rad_s, spin, dt_s):
    """Advance the rotor angles ``phi_rad`` (n,) in place by dt: d phi/dt = -spin omega (about +z), in [0, 2 pi)."""
    for j in range(phi_rad.shape[0]):
        p = phi_rad[j] - spin[j] * omega_rad_s[j] * dt_s
        # what p % 2 pi gives, without its fmod when one turn brings p back (exact: Sterbenz)
        if p >= _TWO_PI:
            p = p - _TWO_PI if p < 2.0 * _TWO_PI else p % _TWO_PI
        elif p < 0.0:
            p = p + _TWO_PI if p >= -_TWO_PI else p % _TWO_PI
        phi_rad[j] = p


@njit(**_JIT)
def motor_noise_step(state, a, sigma, normals):
    """Exact Gauss-Markov step of the speed-noise states ``state`` (n,) in place with standard normal draws
    ``normals`` (n,): n <- a n + sigma sqrt(1 - a^2) N. The noisy speed is omega (1 + state)."""
    g = sigma * math.sqrt(1.0 - a * a)
    for j in range(state.shape[0]):
        state[j] = a * state[j] + g * normals[j]


def motor_noise_coefficients(dt_s: float, robot: RobotParams = PAPER_ROBOT) -> tuple[float, float]:
    """(a, sigma) of ``motor_noise_step`` for a step ``dt_s`` (s)."""
    v = robot.vibration
    return math.exp(-dt_s / v.motor_speed_noise_time_constant_s), v.motor_speed_noise_fraction


def initial_rotor_phases(rng: np.random.Generator, n: int = 6) -> np.ndarray:
    """(n,) uniform rotor angles (rad): each propeller's unbalance starts at its own phase."""
    return rng.uniform(0.0, _TWO_PI, n)


def initial_motor_noise(rng: np.random.Generator, robot: RobotParams = PAPER_ROBOT, n: int = 6) -> np.ndarray:
    """(n,) stationary start of the speed-noise states (so the noise has its variance from t = 0)."""
    return robot.vibration.motor_speed_noise_fraction * rng.standard_normal(n)
