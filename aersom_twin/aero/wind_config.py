"""The wind a scene asks for, as values: ``WindConfig`` (mean, shear, turbulence, gusts; calm by default),
``TurbulenceConfig``, ``GustConfig`` and the MIL-F-8785C low-altitude presets (``mil_f_8785c_wind``).
numpy and the standard library only, so a mission file is parsed without the compiled wind
(``wind.py``'s ``WindField`` and ``wind_at`` take these configurations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

FT = 0.3048  # m per ft (MIL-F-8785C works in feet)
KNOT = 1852.0 / 3600.0  # m/s per knot
# MIL-F-8785C, 3.7.3: wind speed at 20 ft for light / moderate / severe low-altitude turbulence
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}


def mil_f_8785c_low_altitude(altitude_m: float, w20_m_s: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Dryden intensities (sigma_u, sigma_v, sigma_w) (m/s) and scale lengths (L_u, L_v, L_w) (m) of MIL-F-8785C's
    low-altitude model (h < 1000 ft): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, h in ft. Below 10 ft the spec's 10 ft is used."""
    h = max(altitude_m / FT, 10.0)
    d = 0.177 + 0.000823 * h
    L_uv = h / d**1.2 * FT
    s_w = 0.1 * w20_m_s
    s_uv = s_w / d**0.4
    return (s_uv, s_uv, s_w), (L_uv, L_uv, h * FT)


TURBULENCE_MODELS = ("none", "dryden", "gauss_markov")
W20_REFERENCE_HEIGHT_M = 20.0 * 0.3048  # MIL-F-8785C: W20 is the wind at 20 ft (6.1 m)


def _vec3(v, name: str) -> tuple[float, float, float]:
    t = tuple(float(x) for x in v)
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")
    return t  # type: ignore[return-value]


@dataclass(frozen=True, kw_only=True)
class TurbulenceConfig:
    """Turbulence per axis (along-wind u, lateral v, vertical w). ``model``: 'none', 'dryden' (needs
    ``length_scale_m`` and an advection speed: ``advection_speed_m_s``, or the mean wind's speed when None)
    or 'gauss_markov' (needs ``time_constant_s``). ``intensity_m_s``: standard deviations (m/s)."""

    model: str = "none"
    intensity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length_scale_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    time_constant_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    advection_speed_m_s: float | None = None
    sample_dt_s: float = 0.01  # 100 Hz: the Dryden spectra are down > 40 dB at 50 Hz for L >= 1 m, V <= 20 m/s

    def __post_init__(self) -> None:
        if self.model not in TURBULENCE_MODELS:
            raise ValueError(f"turbulence model must be one of {TURBULENCE_MODELS}, got {self.model!r}")
        for name in ("intensity_m_s", "length_scale_m", "time_constant_s"):
            v = _vec3(getattr(self, name), name)
            if any(x < 0 for x in v):
                raise ValueError(f"{name} must be >= 0, got {v}")
            object.__setattr__(self, name, v)
        used = {"dryden": self.length_scale_m, "gauss_markov": self.time_constant_s}.get(self.model)
        if used is not None and any(s > 0 and not x > 0 for s, x in zip(self.intensity_m_s, used)):
            what = "length_scale_m" if self.model == "dryden" else "time_constant_s"
            raise ValueError(f"{self.model} turbulence needs {what} > 0 on every axis with an intensity")
        if self.advection_speed_m_s is not None and not self.advection_speed_m_s >= 0:
            raise ValueError("advection_speed_m_s must be >= 0")
        if not self.sample_dt_s > 0:
            raise ValueError("sample_dt_s must be > 0")


@dataclass(frozen=True, kw_only=True)
class GustConfig:
    """A discrete 1 - cosine gust (MIL-F-8785C 3.7.2 shape, in time): starts at ``at_s``, peaks at
    ``peak_m_s`` (3,) (m/s, in I) halfway through ``duration_s``."""

    at_s: float
    peak_m_s: tuple[float, float, float]
    duration_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "peak_m_s", _vec3(self.peak_m_s, "peak_m_s"))
        if not (math.isfinite(self.at_s) and self.duration_s > 0 and math.isfinite(self.duration_s)):
            raise ValueError("a gust needs a finite at_s and duration_s > 0")


@dataclass(frozen=True, kw_only=True)
class WindConfig:
    """The wind of a scene. Default: calm air."""

    mean_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # at reference_height_m, in I
    shear_exponent: float = 0.0
    reference_height_m: float = 10.0
    ground_height_m: float = 0.0  # z_I of the ground the heights are measured from
    turbulence: TurbulenceConfig = field(default_factory=TurbulenceConfig)
    gusts: tuple[GustConfig, ...] = ()
    taylor_origin_I_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    taylor_extent_m: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean_m_s", _vec3(self.mean_m_s, "mean_m_s"))
        object.__setattr__(self, "taylor_origin_I_m", _vec3(self.taylor_origin_I_m, "taylor_origin_I_m"))
        object.__setattr__(self, "gusts", tuple(self.gusts))
        if not (0.0 <= self.shear_exponent <= 1.0):
            raise ValueError("shear_exponent must be in [0, 1]")
        if not self.reference_height_m > 0 or not self.taylor_extent_m >= 0:
            raise ValueError("reference_height_m must be > 0 and taylor_extent_m >= 0")
        if self.turbulence.model == "dryden" and any(s > 0 for s in self.turbulence.intensity_m_s) \
                and not self.advection_speed_m_s > 0:
            raise ValueError("Dryden turbulence needs a mean wind or turbulence.advection_speed_m_s > 0 (T = L / V)")

    @property
    def advection_speed_m_s(self) -> float:
        """V of Taylor's hypothesis: the turbulence's own, else the horizontal mean wind at the reference height."""
        if self.turbulence.advection_speed_m_s is not None:
            return float(self.turbulence.advection_speed_m_s)
        return math.hypot(self.mean_m_s[0], self.mean_m_s[1])

    @property
    def wind_axes_I(self) -> np.ndarray:
        """R_IW (3, 3): columns u (horizontal mean-wind direction, x_I in calm air), v = z x u, w = z_I."""
        h = math.hypot(self.mean_m_s[0], self.mean_m_s[1])
        u = np.array([self.mean_m_s[0] / h, self.mean_m_s[1] / h, 0.0]) if h > 1e-9 else np.array([1.0, 0.0, 0.0])
        return np.column_stack([u, [-u[1], u[0], 0.0], [0.0, 0.0, 1.0]])


def mil_f_8785c_wind(severity: str = "light", *, altitude_m: float = 10.0, direction_deg: float = 0.0,
                     model: str = "dryden", shear_exponent: float = 1.0 / 7.0) -> WindConfig:
    """Outdoor wind with MIL-F-8785C low-altitude turbulence: W20 = 15 / 30 / 45 kt ('light' / 'moderate' /
    'severe') blowing towards ``direction_deg`` (from x_I, about z_I) at 20 ft, power-law shear, Dryden
    intensities and scale lengths at ``altitude_m``. ``model='gauss_markov'`` keeps the intensities with
    T = L / V as time constants (first-order spectra on all axes)."""
    if severity not in W20_KNOTS:
        raise ValueError(f"severity must be one of {tuple(W20_KNOTS)}, got {severity!r}")
    w20 = W20_KNOTS[severity] * KNOT
    sigma, L = mil_f_8785c_low_altitude(altitude_m, w20)
    # mean wind at the altitude (the spec's 10 ft floor, as for the turbulence)
    V = w20 * (max(altitude_m, 10.0 * 0.3048) / W20_REFERENCE_HEIGHT_M) ** shear_exponent
    psi = math.radians(direction_deg)
    if model == "dryden":
        turb = TurbulenceConfig(model="dryden", intensity_m_s=sigma, length_scale_m=L, advection_speed_m_s=V)
    else:
        turb = TurbulenceConfig(model=model, intensity_m_s=sigma, time_constant_s=tuple(x / V for x in L),
                                advection_speed_m_s=V)
    return WindConfig(mean_m_s=(w20 * math.cos(psi), w20 * math.sin(psi), 0.0), shear_exponent=shear_exponent,
                      reference_height_m=W20_REFERENCE_HEIGHT_M, turbulence=turb)


CALM = WindConfig()


__all__ = ["CALM", "GustConfig", "KNOT", "TURBULENCE_MODELS", "TurbulenceConfig", "W20_KNOTS",
           "WindConfig", "mil_f_8785c_low_altitude", "mil_f_8785c_wind"]
