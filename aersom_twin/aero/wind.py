"""Wind: the seeded ``WindField`` and the compiled ``wind_at`` (the scene configuration, ``WindConfig``, and
the MIL-F-8785C presets live in ``wind_config.py`` and are re-exported here).

The wind at a point p and time t is

    mean(h) + turbulence(t - delay(p)) + sum of gusts(t - delay(p)),

* mean: ``mean_m_s`` at ``reference_height_m`` with the power-law shear (h / h_ref)^alpha over the height
  h above ``ground_height_m`` (alpha = 1/7: the classic neutral open-terrain profile, Peterson & Hennessey,
  J. Appl. Meteor. 17, 1978; IEC 61400-1 uses 0.2); alpha = 0 is uniform.
* turbulence: Dryden (MIL-F-8785C forming filters) or first-order Gauss-Markov per axis, u along the mean
  wind, v lateral, w up (_turbulence.py), one stationary series sampled every ``sample_dt_s``.
* gusts: discrete 1 - cosine gusts, each (peak / 2)(1 - cos(2 pi (t - at) / duration)) during ``duration_s``.
* delay: Taylor's frozen turbulence, the field advected by the mean wind: a point d metres downwind of
  ``taylor_origin_I_m`` sees what the origin saw d / V earlier (V the advection speed); points further
  than ``taylor_extent_m`` along the wind are clamped to it. No shift when V = 0.

Cost per step: ``WindField.step(dt)`` only advances the clock (and every ``chunk`` samples draws the next
block of turbulence); ``at(p_I)`` is one compiled call. The compiled ``wind_at`` reads the same arrays
(``kernel_arrays``), so the plant's kernel evaluates the wind itself between two ``prepare`` calls.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numba import njit

from aersom_twin.aero._turbulence import TurbulenceGenerator
from aersom_twin.aero.coefficients import _JIT
from aersom_twin.aero.wind_config import (  # noqa: F401 - the configurations, re-exported
    CALM,
    TURBULENCE_MODELS,
    GustConfig,
    TurbulenceConfig,
    WindConfig,
    mil_f_8785c_wind,
)

_V_MIN_M_S = 1e-3  # below this the frozen field does not move: no Taylor shift

# WindField parameter array (``kernel_arrays``), indices
(WP_DT, WP_FIRST, WP_END, WP_CAP, WP_MX, WP_MY, WP_MZ, WP_SHEAR, WP_HREF, WP_GROUND, WP_OX, WP_OY, WP_OZ,
 WP_UX, WP_UY, WP_UZ, WP_V, WP_MAXDELAY, WP_TURB, WP_SIZE) = range(20)


@njit(**_JIT)
def wind_at(t_s, p_I, wp, table, gusts, out_I):
    """Wind (m/s, in I) at point ``p_I`` (3,) (m, I) and time ``t_s`` into ``out_I`` (3,). ``wp`` (WP_SIZE,),
    ``table`` (cap, 3) turbulence ring buffer, ``gusts`` (g, 5) rows [at_s, duration_s, peak xyz]: the arrays
    of ``WindField.kernel_arrays()``, valid for times up to its last ``prepare``."""
    h = p_I[2] - wp[WP_GROUND]
    alpha = wp[WP_SHEAR]
    s = 1.0
    if alpha != 0.0:
        s = (h / wp[WP_HREF]) ** alpha if h > 0.0 else 0.0
    out_I[0] = wp[WP_MX] * s
    out_I[1] = wp[WP_MY] * s
    out_I[2] = wp[WP_MZ] * s
    tau = t_s
    if wp[WP_V] > 0.0:
        d = ((p_I[0] - wp[WP_OX]) * wp[WP_UX] + (p_I[1] - wp[WP_OY]) * wp[WP_UY]
             + (p_I[2] - wp[WP_OZ]) * wp[WP_UZ]) / wp[WP_V]
        m = wp[WP_MAXDELAY]
        tau = t_s - min(max(d, -m), m)
    if wp[WP_TURB] != 0.0:
        x = tau / wp[WP_DT]
        i0 = np.floor(x)
        lo, hi = wp[WP_FIRST], wp[WP_END] - 2.0
        if i0 < lo:  # outside what prepare() covered: hold the nearest sample
            i0, x = lo, lo
        elif i0 > hi:
            i0, x = hi, hi + 1.0
        f = x - i0
        cap = int(wp[WP_CAP])
        a = int(i0) % cap
        b = (a + 1) % cap
        for i in range(3):
            out_I[i] += (1.0 - f) * table[a, i] + f * table[b, i]
    for g in range(gusts.shape[0]):
        tt = tau - gusts[g, 0]
        if 0.0 <= tt <= gusts[g, 1]:
            c = 0.5 * (1.0 - math.cos(2.0 * math.pi * tt / gusts[g, 1]))
            for i in range(3):
                out_I[i] += c * gusts[g, 2 + i]


@njit(**_JIT)
def wind_at_points(t_s, p_I, wp, table, gusts, out_I):
    """``wind_at`` for each row of ``p_I`` (n, 3) into ``out_I`` (n, 3)."""
    for k in range(p_I.shape[0]):
        wind_at(t_s, p_I[k], wp, table, gusts, out_I[k])


class WindField:
    """The seeded wind of one run. ``step(dt)`` advances its clock; ``at(p_I)`` / ``at_points(P_I)`` give
    the wind now. For the compiled kernel: ``prepare(t_until_s)`` before a run of steps up to t_until_s
    (at most ``lookahead_s`` ahead of ``t_s``), then ``wind_at(t, p, *kernel_arrays())`` inside it; the
    arrays are fixed for the life of the field and refilled in place. The state (clock, filter states,
    ring buffer) lives here, in Python."""

    def __init__(self, config: WindConfig, rng: np.random.Generator, *, t0_s: float = 0.0,
                 lookahead_s: float = 1.0, chunk: int = 256) -> None:
        self.config, self.lookahead_s = config, float(lookahead_s)
        tc = config.turbulence
        self._dt = tc.sample_dt_s
        V = config.advection_speed_m_s
        wp = np.zeros(WP_SIZE)
        wp[WP_DT] = self._dt
        wp[WP_MX:WP_MZ + 1] = config.mean_m_s
        wp[WP_SHEAR], wp[WP_HREF], wp[WP_GROUND] = config.shear_exponent, config.reference_height_m, \
            config.ground_height_m
        wp[WP_OX:WP_OZ + 1] = config.taylor_origin_I_m
        R_IW = config.wind_axes_I
        self._max_delay = 0.0
        if V > _V_MIN_M_S:
            wp[WP_UX:WP_UZ + 1] = R_IW[:, 0]
            wp[WP_V] = V
            self._max_delay = config.taylor_extent_m / V
        wp[WP_MAXDELAY] = self._max_delay
        on = tc.model != "none" and any(s > 0 for s in tc.intensity_m_s)
        wp[WP_TURB] = float(on)
        self._gen: TurbulenceGenerator | None = None
        # ring buffer: history back to t - max_delay, future up to t + lookahead + max_delay, plus a chunk
        span = 2.0 * self._max_delay + self.lookahead_s + 4.0 * self._dt
        cap = math.ceil(span / self._dt) + 2 * chunk + 4 if on else 2
        self._table = np.zeros((cap, 3))
        wp[WP_CAP] = cap
        if on:
            if tc.model == "dryden":
                kinds, T = ("first", "second", "second"), np.array(tc.length_scale_m) / V
            else:
                kinds, T = ("first", "first", "first"), np.array(tc.time_constant_s)
            self._gen = TurbulenceGenerator(kinds, tc.intensity_m_s, T, self._dt, R_IW, rng, chunk=chunk)
            # sample index i is at time i * dt; start the buffer max_delay before t0
            i_start = math.floor((t0_s - self._max_delay) / self._dt) - 1
            wp[WP_FIRST] = wp[WP_END] = i_start
        self._wp = wp
        g = config.gusts
        self._gusts = np.array([[x.at_s, x.duration_s, *x.peak_m_s] for x in g], float).reshape(len(g), 5)
        self._t = float(t0_s)
        self._out = np.zeros(3)
        self.prepare(self._t)

    @property
    def t_s(self) -> float:
        return self._t

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wp (WP_SIZE,), table (cap, 3), gusts (g, 5)), the arguments after ``t_s, p_I`` of ``wind_at``."""
        return self._wp, self._table, self._gusts

    def prepare(self, t_until_s: float) -> None:
        """Make ``wind_at`` valid for every time in [t_s, t_until_s] at every point within the Taylor extent."""
        if t_until_s > self._t + self.lookahead_s + 1e-9:
            raise ValueError(f"prepare: {t_until_s:g} s is beyond the lookahead ({self.lookahead_s:g} s from "
                             f"{self._t:g} s)")
        if self._gen is None:
            return
        wp, cap = self._wp, self._table.shape[0]
        need = math.ceil((t_until_s + self._max_delay) / self._dt) + 2
        while wp[WP_END] < need:
            block = self._gen.next_chunk()
            end = int(wp[WP_END])
            idx = np.arange(end, end + block.shape[0]) % cap
            self._table[idx] = block
            wp[WP_END] = end + block.shape[0]
            wp[WP_FIRST] = max(wp[WP_FIRST], wp[WP_END] - cap)

    def add_gust(self, gust: GustConfig) -> None:
        """Add a gust (its ``at_s`` on this field's clock) to the field, dropping the gusts already over; the
        turbulence goes on as it was. ``kernel_arrays()[2]`` is a new array afterwards."""
        keep = tuple(g for g in self.config.gusts if g.at_s + g.duration_s > self._t) + (gust,)
        self.config = replace(self.config, gusts=keep)
        self._gusts = np.array([[x.at_s, x.duration_s, *x.peak_m_s] for x in keep], float).reshape(len(keep), 5)

    def step(self, dt_s: float) -> None:
        """Advance the clock by ``dt_s`` (s)."""
        self._t += dt_s
        self.prepare(self._t)

    def at(self, p_I) -> np.ndarray:
        """Wind (3,) (m/s, I) at ``p_I`` (3,) (m, I) now."""
        out = np.empty(3)
        wind_at(self._t, np.asarray(p_I, float), self._wp, self._table, self._gusts, out)
        return out

    def at_points(self, p_I) -> np.ndarray:
        """Wind (n, 3) (m/s, I) at each row of ``p_I`` (n, 3) (m, I) now."""
        P = np.ascontiguousarray(p_I, dtype=float).reshape(-1, 3)
        out = np.empty_like(P)
        wind_at_points(self._t, P, self._wp, self._table, self._gusts, out)
        return out

    def series(self, p_I, duration_s: float, dt_s: float) -> np.ndarray:
        """Wind (n, 3) at the fixed point ``p_I`` every ``dt_s`` from now for ``duration_s``, advancing the
        clock (a convenience for analysis and tests)."""
        n = int(round(duration_s / dt_s))
        out = np.empty((n, 3))
        p = np.asarray(p_I, float)
        for k in range(n):
            wind_at(self._t, p, self._wp, self._table, self._gusts, out[k])
            self.step(dt_s)
        return out
