"""Pneumatics plant of the twin: vacuum pumps, ON/OFF solenoid valves driven by PWM, chamber and
stiffening-layer pressure dynamics with physical limits, ZSE30A pressure sensors with noise, and
the bellows' asymmetric pressure-to-pull hysteresis (a Prandtl-Ishlinskii element with its own
parameters, ``params.PNEUMATICS``; the arm controller identifies its own model, never these).

Pure numpy (no mujoco); the Twin steps it at the physics rate. Pressures are gauge kPa (<= 0).
"""

from __future__ import annotations

import math

import numpy as np

from aersom_twin.params import PNEUMATICS, SOFT_ARM, PneumaticsParams, SoftArmParams


class PlayOperators:
    """A bank of backlash (play) operators of radii ``r`` (n,), vector input per channel.

    The state is held as plain floats (``state`` gives it as a (channels, n) array): the plant
    updates it every physics step through ``update_floats``, where numpy's per-call overhead on
    3 x 4 arrays would cost more than the arithmetic."""

    def __init__(self, radii: np.ndarray, channels: int) -> None:
        self.r = np.asarray(radii, float)
        self._r = [float(v) for v in self.r]
        self._s = [[0.0] * len(self._r) for _ in range(channels)]

    @property
    def state(self) -> np.ndarray:
        return np.array(self._s, float).reshape(len(self._s), len(self._r))

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self._s = np.broadcast_to(np.asarray(value, float), (len(self._s), len(self._r))).tolist()

    def reset(self, x0: np.ndarray) -> None:
        self._s = [[float(x)] * len(self._r) for x in np.asarray(x0, float)]

    def update(self, x: np.ndarray) -> np.ndarray:
        """Input (channels,) -> outputs (channels, n)."""
        x = np.asarray(x, float)[:, None]
        st = np.minimum(np.maximum(self.state, x - self.r), x + self.r)
        self._s = st.tolist()
        return st

    def update_floats(self, xs) -> list[list[float]]:
        """``update`` on plain floats (same arithmetic): inputs (channels floats) -> rows."""
        rr = self._r
        self._s = s = [[min(max(v, x - r), x + r) for v, r in zip(row, rr)] for row, x in zip(self._s, xs)]
        return s


class BellowsHysteresis:
    """Effective pull pressure of each bellows from its chamber pressure (kPa -> kPa):
    y = a1 p + a2 p^2 / |p_pump| + sum_i w_i play_{r_i}(p). The quadratic term makes the loop
    asymmetric (suction and release branches differ in shape, not only in offset)."""

    def __init__(self, params: PneumaticsParams = PNEUMATICS, channels: int = 3) -> None:
        self.p = params
        self.play = PlayOperators(np.asarray(params.hyst_play_radii_kpa), channels)
        self.w = np.asarray(params.hyst_play_weights, float)
        self._w = [float(v) for v in self.w]
        self.scale = abs(params.pump_vacuum_kpa)

    def reset(self, p_kpa: np.ndarray) -> None:
        self.play.reset(p_kpa)

    def update(self, p_kpa: np.ndarray) -> np.ndarray:
        p = np.asarray(p_kpa, float)
        y = self.p.hyst_linear * p - self.p.hyst_quadratic * p * p / self.scale + self.play.update(p) @ self.w
        return np.minimum(y, 0.0)

    def update_floats(self, ps) -> list[float]:
        """``update`` on plain floats (channels,) -> list; the weighted sum in the order numpy's
        small matmul uses (even terms + odd terms), so both paths agree to the bit here."""
        lin, quad, sc = self.p.hyst_linear, self.p.hyst_quadratic, self.scale
        w = self._w
        rr = self.play._r
        n = len(rr)
        out = []
        rows = []
        for p, row in zip(ps, self.play._s):
            new = []
            ev = od = 0.0
            for i in range(n):
                r = rr[i]
                v = row[i]
                lo = p - r
                if v < lo:  # max(v, p - r)
                    v = lo
                hi = p + r
                if v > hi:  # min(., p + r)
                    v = hi
                new.append(v)
                if i < 2:
                    if i == 0:
                        ev = v * w[0]
                    else:
                        od = v * w[1]
                elif i % 2 == 0:
                    ev = ev + v * w[i]
                else:
                    od = od + v * w[i]
            rows.append(new)
            y = lin * p - quad * p * p / sc + (ev + od)
            out.append(y if y < 0.0 else 0.0)
        self.play._s = rows
        return out


# a chamber within this of its valve's target (1 mPa, 1e-4 of the sensor's resolution) is there
SETTLED_KPA = 1e-6


class PneumaticsPlant:
    """Three chamber circuits and the stiffening-layer circuit (u_s).

    Each chamber has one 3/2 ON/OFF valve: ON connects it to the pump (first-order approach to the
    pump vacuum), OFF vents it to atmosphere. A valve driver turns the commanded pressure into a
    PWM duty at ``valve_pwm_hz`` (feed-forward duty plus proportional correction on the sensed
    pressure); within a PWM period the valve is ON for the first duty fraction. The layer valve is
    plain ON/OFF from the jam command.
    """

    def __init__(self, params: PneumaticsParams = PNEUMATICS, arm: SoftArmParams = SOFT_ARM) -> None:
        self.params = params
        self.arm = arm
        self.hysteresis = BellowsHysteresis(params)
        self.reset()

    def reset(self) -> None:
        self._decay_dt = -1.0
        self.p_chamber_kpa = self._p_arr = np.zeros(3)
        self.p_layer_kpa = 0.0
        self.valve_on = np.zeros(3, bool)
        self._von = (False, False, False)
        self._on_until = [0.0, 0.0, 0.0]
        self._p = [0.0, 0.0, 0.0]
        self._hyst_in = None  # the chamber pressures the hysteresis state last saw
        self.layer_valve_on = False
        self.duty = np.zeros(3)
        self._pwm_phase_s = 0.0
        self.hysteresis.reset(self.p_chamber_kpa)
        self.effective_kpa = np.zeros(3)

    def _duty(self, p_cmd_kpa: np.ndarray, p_meas_kpa: np.ndarray) -> np.ndarray:
        pp = self.params
        p_cmd = np.clip(p_cmd_kpa, self.arm.pressure_min_kpa, self.arm.pressure_max_kpa)
        # steady state of the ON/OFF cycle: p = d tv pump / (d tv + (1-d) te) -> invert for d
        te, tv = pp.evacuate_time_constant_s, pp.vent_time_constant_s
        frac = np.clip(p_cmd / pp.pump_vacuum_kpa, 0.0, 1.0)
        d_ff = frac * te / (tv * (1.0 - frac) + frac * te + 1e-12)
        d = d_ff + pp.driver_gain_per_kpa * (p_meas_kpa - p_cmd)
        d = np.where(p_cmd >= -1e-9, 0.0, d)  # zero command: vent fully
        d = np.where(p_cmd <= pp.pump_vacuum_kpa + 1e-9, 1.0, d)
        return np.clip(d, 0.0, 1.0)

    def step(self, dt_s: float, p_cmd_kpa: np.ndarray, p_meas_kpa: np.ndarray, jam: bool) -> np.ndarray:
        """Advance by dt_s. ``p_meas_kpa`` (3,) the driver's sensed pressures. Returns the
        effective pull pressures (3,) (hysteresis output) that the bellows apply."""
        pp = self.params
        period = 1.0 / self.arm.valve_pwm_hz
        if self._pwm_phase_s <= 1e-12:
            self.duty = self._duty(np.asarray(p_cmd_kpa, float), np.asarray(p_meas_kpa, float))
            self._on_until = (self.duty * period - 1e-12).tolist()
        ph = self._pwm_phase_s
        u0, u1, u2 = self._on_until
        von = (ph < u0, ph < u1, ph < u2)
        if von != self._von:
            self._von = von
            self.valve_on = np.array(von, bool)
        self._pwm_phase_s += dt_s
        if self._pwm_phase_s >= period - 1e-12:
            self._pwm_phase_s = 0.0
        if self._decay_dt != dt_s:  # exact first-order decay factors for this step size
            self._decay_dt = dt_s
            self._a_on = math.exp(-dt_s / pp.evacuate_time_constant_s)
            self._a_off = math.exp(-dt_s / pp.vent_time_constant_s)
            self._a_lon = math.exp(-dt_s / pp.layer_evacuate_time_constant_s)
            self._a_loff = math.exp(-dt_s / pp.layer_vent_time_constant_s)
        # plain-float per-channel arithmetic (same operations as the array form)
        pump, a_on, a_off = pp.pump_vacuum_kpa, self._a_on, self._a_off
        lo, hi = self.arm.pressure_min_kpa, self.arm.pressure_max_kpa
        if self.p_chamber_kpa is not self._p_arr:  # set from outside: take it over
            self._p = [float(v) for v in self.p_chamber_kpa]
        ps = []
        for on, p in zip(von, self._p):
            target = pump if on else 0.0
            p = target + (p - target) * (a_on if on else a_off)
            if -SETTLED_KPA < p - target < SETTLED_KPA:  # arrived: the decay would only crawl in the last digits
                p = target
            ps.append(min(max(p, lo), hi))
        self.layer_valve_on = bool(jam)
        lt = pp.pump_vacuum_kpa if jam else 0.0
        self.p_layer_kpa = lt + (self.p_layer_kpa - lt) * (self._a_lon if jam else self._a_loff)
        if ps == self._p and self._hyst_in == ps:
            # settled (vented or fully evacuated, valves steady): the play operators are idempotent
            # for a repeated input, so the hysteresis output is the last one, exactly
            return self.effective_kpa
        self._p = ps
        self.p_chamber_kpa = self._p_arr = np.array(ps)
        self._hyst_in = ps
        self.effective_kpa = np.array(self.hysteresis.update_floats(ps))
        return self.effective_kpa

    def set_layer_pressure(self, p_kpa: float) -> None:
        """Force the layer pressure (reset to a jammed or vented start)."""
        self.p_layer_kpa = float(np.clip(p_kpa, self.params.pump_vacuum_kpa, 0.0))


def sense_pressure(p_kpa: np.ndarray, rng: np.random.Generator, arm: SoftArmParams = SOFT_ARM) -> np.ndarray:
    """ZSE30A reading: noise, clipped to the sensor range, 0.1 kPa display resolution."""
    lo, hi = arm.pressure_sensor_range_kpa
    noisy = np.asarray(p_kpa, float) + rng.normal(0.0, arm.pressure_sensor_noise_kpa, np.shape(p_kpa))
    return np.round(np.clip(noisy, lo, hi), 1)


__all__ = ["BellowsHysteresis", "PlayOperators", "PneumaticsPlant", "sense_pressure"]
