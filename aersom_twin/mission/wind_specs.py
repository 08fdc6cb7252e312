"""The mission format's air: ``scene.wind`` (mean wind, turbulence, gusts, shear or a MIL-F-8785C
preset) as strict frozen dataclasses, and ``wind_config``, which turns it into the twin's
``aero.WindConfig``. Imports the standard library, aero and mission._spec only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from aersom_twin.aero.wind_config import GustConfig, TurbulenceConfig, WindConfig, mil_f_8785c_wind
from aersom_twin.mission._spec import spec

Vec3 = tuple[float, float, float]
_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class Turbulence:
    """Stationary turbulence per axis (u along the mean wind, v lateral, w vertical), seeded by the mission
    seed: Dryden (MIL-F-8785C forming filters, needs ``length_scale_m`` and a mean wind to carry the frozen
    field) or first-order Gauss-Markov (needs ``time_constant_s``)."""

    model: Literal["none", "dryden", "gauss_markov"] = spec(doc="turbulence model", default="none")
    intensity_m_s: Vec3 = spec(doc="standard deviations sigma_u, sigma_v, sigma_w", default=_ZERO3,
                               items_min=[0.0] * 3, items_max=[20.0] * 3, unit="m/s")
    length_scale_m: Vec3 = spec(doc="Dryden scale lengths L_u, L_v, L_w (every axis with an intensity needs one)",
                                default=_ZERO3, items_min=[0.0] * 3, items_max=[5000.0] * 3, unit="m")
    time_constant_s: Vec3 = spec(doc="Gauss-Markov correlation times (every axis with an intensity needs one)",
                                 default=_ZERO3, items_min=[0.0] * 3, items_max=[600.0] * 3, unit="s")


@dataclass(frozen=True, kw_only=True)
class WindGust:
    """A discrete 1 - cosine wind gust: the air velocity rises from 0 to ``peak_m_s`` halfway through
    ``duration_s`` and back (MIL-F-8785C 3.7.2 shape, in time)."""

    at_s: float = spec(doc="start time", minimum=0.0, maximum=3600.0, unit="s")
    peak_m_s: Vec3 = spec(doc="peak air velocity in the inertial frame", items_min=[-50.0] * 3,
                          items_max=[50.0] * 3, unit="m/s")
    duration_s: float = spec(doc="gust length", exclusive_minimum=0.0, maximum=600.0, unit="s")


@dataclass(frozen=True, kw_only=True)
class Wind:
    """The air the robot flies in (calm by default): mean wind with power-law shear, turbulence and gusts,
    or a MIL-F-8785C low-altitude preset (mean wind W20 at 20 ft, shear 1/7, Dryden turbulence at the
    start height; gusts may be added to it). Taylor's frozen turbulence: the field moves with the mean wind."""

    preset: Literal["light", "moderate"] | None = spec(
        doc="MIL-F-8785C turbulence (W20 = 15 / 30 kt, 7.7 / 15.4 m/s) instead of mean_m_s, turbulence and shear",
        default=None)
    direction_deg: float = spec(doc="preset only: direction the wind blows towards, from x_I about z_I",
                                default=0.0, minimum=-180.0, maximum=180.0, unit="deg")
    mean_m_s: Vec3 = spec(doc="mean air velocity in the inertial frame at reference_height_m", default=_ZERO3,
                          items_min=[-50.0] * 3, items_max=[50.0] * 3, unit="m/s")
    shear_exponent: float = spec(doc="power-law shear alpha: mean (h / reference_height_m)^alpha over the floor",
                                 default=0.0, minimum=0.0, maximum=1.0)
    reference_height_m: float = spec(doc="height of mean_m_s above the floor", default=10.0,
                                     exclusive_minimum=0.0, maximum=1000.0, unit="m")
    turbulence: Turbulence = spec(doc="turbulence", default=Turbulence())
    gusts: tuple[WindGust, ...] = spec(doc="discrete gusts", default=())
    ramp_s: float = spec(doc="the mean wind rises linearly from calm over the first ramp_s of the run (0: there "
                             "from the start, a step the hovering robot meets at t = 0)", default=0.0, minimum=0.0,
                         maximum=600.0, unit="s")


def wind_errors(w: Wind, file: str, key: str = "scene.wind") -> list[str]:
    """The combinations ``wind_config`` would refuse, as mission errors (checked before anything runs)."""
    errs = []
    if w.preset is not None and (any(w.mean_m_s) or w.turbulence != Turbulence() or w.shear_exponent != 0.0):
        errs.append(f"{file}: {key}.preset: a preset sets the mean wind, its shear and the turbulence; give "
                    "either preset or mean_m_s / turbulence / shear_exponent")
    if w.preset is None:
        try:
            wind_config(w, 1.0)
        except ValueError as exc:
            errs.append(f"{file}: {key}.turbulence: {exc}")
    return errs


def wind_config(w: Wind, altitude_m: float) -> WindConfig:
    """The twin's ``WindConfig`` of ``w``; a preset's turbulence is MIL-F-8785C's at ``altitude_m``."""
    gusts = tuple(GustConfig(at_s=g.at_s, peak_m_s=g.peak_m_s, duration_s=g.duration_s) for g in w.gusts)
    if w.preset is not None:
        base = mil_f_8785c_wind(w.preset, altitude_m=altitude_m, direction_deg=w.direction_deg)
        return WindConfig(mean_m_s=base.mean_m_s, shear_exponent=base.shear_exponent,
                          reference_height_m=base.reference_height_m, turbulence=base.turbulence, gusts=gusts)
    t = w.turbulence
    turb = TurbulenceConfig(model=t.model, intensity_m_s=t.intensity_m_s, length_scale_m=t.length_scale_m,
                            time_constant_s=t.time_constant_s)
    return WindConfig(mean_m_s=w.mean_m_s, shear_exponent=w.shear_exponent, reference_height_m=w.reference_height_m,
                      turbulence=turb, gusts=gusts)


__all__ = ["Turbulence", "Wind", "WindGust", "wind_config", "wind_errors"]
