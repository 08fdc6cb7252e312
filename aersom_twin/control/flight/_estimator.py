"""Generalized-momentum external wrench estimator (Eq.FlightControl.1-2), discrete time.

    W_e_hat = K_e [ M t_b - M t_b(0) - sum dt (W_c - C t_b - G + W_m + W_e_hat) ]

so that, in continuous time, dW_e_hat/dt = K_e (W_e - W_e_hat) (Eq.FlightControl.2): a first-order
low pass of the true external wrench with time constants 1/K_e. The linear momentum is written in
I (m_s v_IB), which is Eq.FlightControl.1's body-frame form multiplied by R_IB
(R_IB (m v_b' + m w x v_b) = m v_IB'), and avoids the noisy w x v term of mocap rates; the angular
momentum J_b w_b stays in B. The force estimate is returned in B like the torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aersom_twin.control.flight._fast import cross
from aersom_twin.params import FLIGHT_CONTROL, GRAVITY_M_S2, VEHICLE


@dataclass(frozen=True, kw_only=True)
class WrenchEstimatorConfig:
    """``ke_diag`` (6,) K_e of Table_Parameter (1/s); ``mass_kg`` m_s; ``inertia_B_kgm2`` diag J_b."""

    ke_diag: tuple[float, ...] = FLIGHT_CONTROL.ke_diag
    mass_kg: float = VEHICLE.total_mass_kg
    inertia_B_kgm2: tuple[float, float, float] = VEHICLE.inertia_B_kgm2

    def __post_init__(self) -> None:
        if len(self.ke_diag) != 6 or any(not (k > 0.0) for k in self.ke_diag):
            raise ValueError(f"ke_diag must be 6 positive gains, got {self.ke_diag!r}")
        if not self.mass_kg > 0.0 or len(self.inertia_B_kgm2) != 3 or any(not (j > 0) for j in self.inertia_B_kgm2):
            raise ValueError("mass_kg and inertia_B_kgm2 must be positive")


class WrenchEstimator:
    """Momentum observer; call ``update`` once per control period with the wrenches that acted."""

    def __init__(self, config: WrenchEstimatorConfig | None = None) -> None:
        self.config = config if config is not None else WrenchEstimatorConfig()
        c = self.config
        self._ke_f = np.asarray(c.ke_diag[:3], dtype=float)
        self._ke_t = np.asarray(c.ke_diag[3:], dtype=float)
        self._m = float(c.mass_kg)
        self._J = np.asarray(c.inertia_B_kgm2, dtype=float)
        self._weight_I = np.array([0.0, 0.0, self._m * GRAVITY_M_S2])
        self.reset()

    def reset(self) -> None:
        self._started = False
        self._lin0 = np.zeros(3)
        self._ang0 = np.zeros(3)
        self._int_lin = np.zeros(3)
        self._int_ang = np.zeros(3)
        self._F_I = np.zeros(3)
        self._tau_B = np.zeros(3)
        self._R = np.eye(3)

    @property
    def wrench_B(self) -> np.ndarray:
        """Latest estimate (6,) [F_e; tau_e] in B (force rotated with the last R_IB)."""
        return np.concatenate([self._R.T @ self._F_I, self._tau_B]) if self._started else np.zeros(6)

    @property
    def force_I(self) -> np.ndarray:
        return self._F_I.copy()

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
        R = np.asarray(R_IB, dtype=float)
        w = np.asarray(omega_B, dtype=float)
        lin = self._m * np.asarray(v_IB, dtype=float)
        if momentum_m_rel_I is not None:
            lin = lin + np.asarray(momentum_m_rel_I, dtype=float)
        Jw = self._J * w
        self._R = R
        if not self._started:
            self._lin0, self._ang0 = lin.copy(), Jw.copy()
            self._started = True
            return self.wrench_B
        Wc = np.asarray(wrench_c_B, dtype=float)
        Wm = np.asarray(wrench_m_B, dtype=float)
        # model part of the momentum rate (everything except W_e), with the previous estimate
        rhs_lin = R @ (Wc[:3] if momentum_m_rel_I is not None else Wc[:3] + Wm[:3]) - self._weight_I
        rhs_ang = Wc[3:] + Wm[3:] - cross(w, Jw)
        self._int_lin += dt_s * (rhs_lin + self._F_I)
        self._int_ang += dt_s * (rhs_ang + self._tau_B)
        self._F_I = self._ke_f * (lin - self._lin0 - self._int_lin)
        self._tau_B = self._ke_t * (Jw - self._ang0 - self._int_ang)
        return self.wrench_B


__all__ = ["WrenchEstimator", "WrenchEstimatorConfig"]
