"""Generalized-momentum external wrench estimator (Eq.FlightControl.1-2), discrete time.

    W_e_hat = K_e [ M t_b - M t_b(0) - sum dt (W_c - C t_b - G + W_m + W_e_hat) ]

so that, in continuous time, dW_e_hat/dt = K_e (W_e - W_e_hat) (Eq.FlightControl.2): a first-order
low pass of the true external wrench with time constants 1/K_e. The linear momentum is written in
I (m_s v_IB), which is Eq.FlightControl.1's body-frame form multiplied by R_IB
(R_IB (m v_b' + m w x v_b) = m v_IB'), and avoids the noisy w x v term of mocap rates; the angular
momentum J_b w_b stays in B. The force estimate is returned in B like the torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aersom_twin.control.flight import _kernel as _k
from aersom_twin.params import GRAVITY_M_S2, PAPER_ROBOT, RobotParams


@dataclass(frozen=True, kw_only=True)
class WrenchEstimatorConfig:
    """``ke_diag`` (6,) K_e of Table_Parameter (1/s); ``mass_kg`` m_s; ``inertia_B_kgm2`` diag J_b."""

    ke_diag: tuple[float, ...] = PAPER_ROBOT.flight_control.ke_diag
    mass_kg: float = PAPER_ROBOT.vehicle.total_mass_kg
    inertia_B_kgm2: tuple[float, float, float] = PAPER_ROBOT.vehicle.inertia_B_kgm2

    @classmethod
    def for_robot(cls, robot: RobotParams) -> WrenchEstimatorConfig:
        """K_e, m_s and J_b of ``robot``."""
        return cls(ke_diag=robot.flight_control.ke_diag, mass_kg=robot.vehicle.total_mass_kg,
                   inertia_B_kgm2=robot.vehicle.inertia_B_kgm2)

    def __post_init__(self) -> None:
        if len(self.ke_diag) != 6 or any(not (k > 0.0) for k in self.ke_diag):
            raise ValueError(f"ke_diag must be 6 positive gains, got {self.ke_diag!r}")
        if not self.mass_kg > 0.0 or len(self.inertia_B_kgm2) != 3 or any(not (j > 0) for j in self.inertia_B_kgm2):
            raise ValueError("mass_kg and inertia_B_kgm2 must be positive")


class WrenchEstimator:
    """Momentum observer; call ``update`` once per control period with the wrenches that acted. Its
    state is a float64 array (``_kernel.E_*``) that the compiled flight update advances in place."""

    def __init__(self, config: WrenchEstimatorConfig | None = None, *, state: np.ndarray | None = None,
                 prm: np.ndarray | None = None) -> None:
        """``state`` (E_SIZE,) and ``prm`` (EP_SIZE,): float64 arrays to hold the state and constants in
        (views of a flight controller's packed arrays); new arrays when None."""
        self.config = config if config is not None else WrenchEstimatorConfig()
        c = self.config
        self.prm = np.zeros(_k.EP_SIZE) if prm is None else prm
        self.prm[_k.EP_MASS] = float(c.mass_kg)
        self.prm[_k.EP_WEIGHT_Z] = float(c.mass_kg) * GRAVITY_M_S2
        self.prm[_k.EP_KE:_k.EP_KE + 6] = [float(x) for x in c.ke_diag]
        self.prm[_k.EP_J:_k.EP_J + 3] = [float(x) for x in c.inertia_B_kgm2]
        self.state = np.zeros(_k.E_SIZE) if state is None else state
        self.reset()

    def reset(self) -> None:
        st = self.state
        st[:] = 0.0
        st[_k.E_R:_k.E_R + 9] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)  # row-major R_IB

    def preset(self, force_I_n: np.ndarray, torque_B_nm: np.ndarray) -> None:
        """Start the estimate at this wrench (force (3,) in I, torque (3,) in B) from the first update
        on, as an observer that has long converged there: the integrals start at minus the estimate
        over K_e. Cleared by ``reset``; an observer already started is re-based on its next update."""
        F = [float(x) for x in np.asarray(force_I_n, dtype=float).reshape(3)]
        T = [float(x) for x in np.asarray(torque_B_nm, dtype=float).reshape(3)]
        if not all(map(math.isfinite, F + T)):
            raise ValueError(f"preset wrench must be finite, got {F + T!r}")
        st = self.state
        st[_k.E_PRESET_F:_k.E_PRESET_F + 3] = F
        st[_k.E_PRESET_T:_k.E_PRESET_T + 3] = T
        st[_k.E_HAS_PRESET] = 1.0
        st[_k.E_STARTED] = 0.0

    @property
    def pending_preset(self) -> tuple[list[float], list[float]] | None:
        """The preset (force in I, torque in B) the next update starts from; None once consumed."""
        st = self.state
        if st[_k.E_HAS_PRESET] == 0.0:
            return None
        return st[_k.E_PRESET_F:_k.E_PRESET_F + 3].tolist(), st[_k.E_PRESET_T:_k.E_PRESET_T + 3].tolist()

    @property
    def wrench_B(self) -> np.ndarray:
        """Latest estimate (6,) [F_e; tau_e] in B (force rotated with the last R_IB)."""
        out = np.zeros(6)
        _k.estimate_B(self.state, out)
        return out

    @property
    def force_I(self) -> np.ndarray:
        return self.state[_k.E_F_I:_k.E_F_I + 3].copy()

    def update(
        self,
        dt_s: float,
        v_IB: np.ndarray,
        R_IB: np.ndarray,
        omega_B: np.ndarray,
        wrench_c_B: np.ndarray,
        wrench_m_B: np.ndarray,
        momentum_m_rel_I: np.ndarray | None = None,
    ) -> np.ndarray:
        """Advance by ``dt_s``. ``v_IB`` (3,) in I, ``R_IB`` (3, 3), ``omega_B`` (3,) in B: the
        current (measured) twist; ``wrench_c_B``/``wrench_m_B`` (6,) in B: control and coupling
        wrenches during the last period. ``momentum_m_rel_I`` (3,) in I: the manipulator's linear
        momentum relative to B's motion, m_m R_IB (w x p_cm + dp_cm). When given, the linear part
        observes the whole robot's momentum m_s v_IB + that, whose rate is R_IB F_c - m_s g e_3 +
        F_e exactly, so F_m (which is minus the rate of that relative momentum) drops out and no
        acceleration is needed; otherwise F_m of ``wrench_m_B`` is integrated. Returns the
        estimate (6,) in B."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be positive, got {dt_s!r}")
        f64 = lambda x, n: np.ascontiguousarray(x, dtype=float).reshape(n)  # noqa: E731
        use_P = momentum_m_rel_I is not None
        P = f64(momentum_m_rel_I, 3) if use_P else np.zeros(3)
        out = np.zeros(6)
        _k.estimator_update(self.state, self.prm, float(dt_s), f64(v_IB, 3), f64(R_IB, 9), f64(omega_B, 3),
                            f64(wrench_c_B, 6), f64(wrench_m_B, 6), P, use_P, out)
        return out


__all__ = ["WrenchEstimator", "WrenchEstimatorConfig"]
