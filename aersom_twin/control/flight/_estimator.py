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
    """Momentum observer; call ``update`` once per control period with the wrenches that acted."""

    def __init__(self, config: WrenchEstimatorConfig | None = None) -> None:
        self.config = config if config is not None else WrenchEstimatorConfig()
        c = self.config
        self._m = float(c.mass_kg)
        self._weight_z = self._m * GRAVITY_M_S2
        self._ke_fl = [float(x) for x in c.ke_diag[:3]]
        self._ke_tl = [float(x) for x in c.ke_diag[3:]]
        self._Jl = [float(x) for x in c.inertia_B_kgm2]
        self.reset()

    def reset(self) -> None:
        # state as plain floats (3-vectors are faster as Python floats than as numpy arrays)
        self._started = False
        self._preset: tuple[list[float], list[float]] | None = None
        self._lin0 = [0.0, 0.0, 0.0]
        self._ang0 = [0.0, 0.0, 0.0]
        self._int_lin = [0.0, 0.0, 0.0]
        self._int_ang = [0.0, 0.0, 0.0]
        self._F_I = [0.0, 0.0, 0.0]
        self._tau_B = [0.0, 0.0, 0.0]
        self._R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]  # row-major R_IB

    def _wrench_B_list(self) -> list[float]:
        if not self._started:
            return [0.0] * 6
        r, f = self._R, self._F_I
        return [
            r[0] * f[0] + r[3] * f[1] + r[6] * f[2],
            r[1] * f[0] + r[4] * f[1] + r[7] * f[2],
            r[2] * f[0] + r[5] * f[1] + r[8] * f[2],
            *self._tau_B,
        ]

    def preset(self, force_I_n: np.ndarray, torque_B_nm: np.ndarray) -> None:
        """Start the estimate at this wrench (force (3,) in I, torque (3,) in B) from the first update
        on, as an observer that has long converged there: the integrals start at minus the estimate
        over K_e. Cleared by ``reset``; an observer already started is re-based on its next update."""
        F = [float(x) for x in np.asarray(force_I_n, dtype=float).reshape(3)]
        T = [float(x) for x in np.asarray(torque_B_nm, dtype=float).reshape(3)]
        if not all(map(math.isfinite, F + T)):
            raise ValueError(f"preset wrench must be finite, got {F + T!r}")
        self._preset = (F, T)
        self._started = False

    @property
    def wrench_B(self) -> np.ndarray:
        """Latest estimate (6,) [F_e; tau_e] in B (force rotated with the last R_IB)."""
        return np.array(self._wrench_B_list())

    @property
    def force_I(self) -> np.ndarray:
        return np.array(self._F_I)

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
        P = None if momentum_m_rel_I is None else np.asarray(momentum_m_rel_I, dtype=float).tolist()
        return np.array(
            self._update_f(
                dt_s,
                np.asarray(v_IB, dtype=float).tolist(),
                np.asarray(R_IB, dtype=float).ravel().tolist(),
                np.asarray(omega_B, dtype=float).tolist(),
                np.asarray(wrench_c_B, dtype=float).tolist(),
                np.asarray(wrench_m_B, dtype=float).tolist(),
                P,
            )
        )

    def _update_f(self, dt_s, v, r, w, Wc, Wm, P) -> list[float]:
        """``update`` on plain floats: v, w, P lists of 3, r row-major R_IB (9), Wc/Wm lists of 6;
        returns the estimate (6 floats) in B."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be positive, got {dt_s!r}")
        m = self._m
        if P is not None:
            lin = [m * v[0] + P[0], m * v[1] + P[1], m * v[2] + P[2]]
        else:
            lin = [m * v[0], m * v[1], m * v[2]]
        J = self._Jl
        w0, w1, w2 = w
        Jw0, Jw1, Jw2 = J[0] * w0, J[1] * w1, J[2] * w2
        self._R = r
        if not self._started:
            self._lin0, self._ang0 = lin, [Jw0, Jw1, Jw2]
            self._started = True
            if self._preset is not None:
                F, T = self._preset
                self._preset = None
                self._F_I, self._tau_B = F, T
                self._int_lin = [-F[i] / self._ke_fl[i] for i in range(3)]
                self._int_ang = [-T[i] / self._ke_tl[i] for i in range(3)]
            return self._wrench_B_list()
        # model part of the momentum rate (everything except W_e), with the previous estimate
        if P is not None:
            f0, f1, f2 = Wc[0], Wc[1], Wc[2]
        else:
            f0, f1, f2 = Wc[0] + Wm[0], Wc[1] + Wm[1], Wc[2] + Wm[2]
        wz = self._weight_z
        rl0 = r[0] * f0 + r[1] * f1 + r[2] * f2
        rl1 = r[3] * f0 + r[4] * f1 + r[5] * f2
        rl2 = r[6] * f0 + r[7] * f1 + r[8] * f2 - wz
        ra0 = Wc[3] + Wm[3] - (w1 * Jw2 - w2 * Jw1)
        ra1 = Wc[4] + Wm[4] - (w2 * Jw0 - w0 * Jw2)
        ra2 = Wc[5] + Wm[5] - (w0 * Jw1 - w1 * Jw0)
        F, T, il, ia = self._F_I, self._tau_B, self._int_lin, self._int_ang
        il = [il[0] + dt_s * (rl0 + F[0]), il[1] + dt_s * (rl1 + F[1]), il[2] + dt_s * (rl2 + F[2])]
        ia = [ia[0] + dt_s * (ra0 + T[0]), ia[1] + dt_s * (ra1 + T[1]), ia[2] + dt_s * (ra2 + T[2])]
        self._int_lin, self._int_ang = il, ia
        kf, kt, l0, a0 = self._ke_fl, self._ke_tl, self._lin0, self._ang0
        self._F_I = [kf[i] * (lin[i] - l0[i] - il[i]) for i in range(3)]
        self._tau_B = [kt[0] * (Jw0 - a0[0] - ia[0]), kt[1] * (Jw1 - a0[1] - ia[1]), kt[2] * (Jw2 - a0[2] - ia[2])]
        return self._wrench_B_list()


__all__ = ["WrenchEstimator", "WrenchEstimatorConfig"]
