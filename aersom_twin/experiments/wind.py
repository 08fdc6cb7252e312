"""Station keeping in wind, and the ground effect, on the twin in air (no counterpart in the paper,
which flew indoors).

* Station keeping: the robot hovers 10 s at 1.5 m with the arm horizontal (eta = 0) in a mean wind of
  0, 2, ..., 12 m/s along x_I (rising from calm over the first 3 s) with light MIL-F-8785C turbulence
  (the intensities and scale lengths of W20 = 15 kt at the hover height, whatever the mean), the
  stiffening layer jammed and unjammed. Per case, over the last 5 s: the largest position and attitude
  errors, the fraction of controller ticks with a rotor command at its limit (0 or the maximum speed),
  and whether the flight was lost (|e_p| > 1 m or tilt > 60 deg ends it). The same winds again without
  turbulence (``turbulence`` "none": the mean wind alone, rising over the same 3 s), which tells the
  turbulence's part from the mean wind's. ``held_5cm_m_s``: the largest wind held within 5 cm, per layer
  state, with light turbulence; ``held_5cm_steady_m_s`` the same without it (None: not even calm air).
* Ground effect: the vehicle on the test stand with its rotor hubs at 1.7 .. 12 rotor radii above the
  floor, rotors at the hover speeds: the mean thrust factor against Cheeseman & Bennett's
  1 / (1 - (R / 4 z)^2) at each rotor's distance to the floor along its axis, z_hub / cos(tilt) (the
  rays run along the axes; ``cheeseman_bennett_at_hub_height`` gives the curve at the perpendicular
  z_hub too: the 30 deg tilted rotors get ~3/4 of its excess). ``passed``: the twin within 1 % of the
  curve everywhere.

The flight controller is the robot's (the paper's Table_Parameter gains by default; ``--params`` gives
others): with the paper's attitude stiffness (0.3 N m/rad) the attitude does not hold in air.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from aersom_twin.aero import TurbulenceConfig, WindConfig, ground_effect_ratio, mil_f_8785c_wind
from aersom_twin.control.flight import FlightController, FlightControllerConfig
from aersom_twin.experiments import render_rows
from aersom_twin.geometry import rpy_from_matrix
from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.sim import SimulationError, TwinConfig, build_twin
from aersom_twin.vehicle import rotor_geometry

WINDS_M_S = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0)
HOVER_Z_M, HOVER_S, RAMP_S, MEASURE_FROM_S = 1.5, 10.0, 3.0, 5.0
TICK_S = 0.005
HELD_M = 0.05
HUB_HEIGHTS_RADII = (1.7, 2.0, 2.5, 3.0, 4.0, 6.0, 12.0)


def preset_turbulence(severity: str, mean_m_s: float, altitude_m: float = HOVER_Z_M) -> TurbulenceConfig:
    """MIL-F-8785C turbulence of ``severity`` ('light', 'moderate': W20 = 15 / 30 kt) at ``altitude_m``, Dryden,
    carried by the mean wind (at least 1 m/s) whatever the preset's own mean."""
    t = mil_f_8785c_wind(severity, altitude_m=altitude_m).turbulence
    return TurbulenceConfig(model="dryden", intensity_m_s=t.intensity_m_s, length_scale_m=t.length_scale_m,
                            advection_speed_m_s=max(mean_m_s, 1.0))


def light_turbulence(mean_m_s: float, altitude_m: float = HOVER_Z_M) -> TurbulenceConfig:
    """MIL-F-8785C light turbulence (W20 = 15 kt) at ``altitude_m``, carried by the mean wind (at least 1 m/s)."""
    return preset_turbulence("light", mean_m_s, altitude_m)


TURBULENCE_CASES = ("light", "none")
TURBULENCE_LABELS = {"light": "light turbulence", "none": "steady"}  # in the table and the plots
HELD_KEYS = {"light": "held_5cm_m_s", "none": "held_5cm_steady_m_s"}  # the report's key per series


def hover_in_wind(wind_m_s: float, jammed: bool, seed: int, robot: RobotParams = PAPER_ROBOT, *,
                  hover_s: float = HOVER_S, ramp_s: float = RAMP_S, measure_from_s: float = MEASURE_FROM_S,
                  turbulence: str = "light") -> dict:
    """One station-keeping case (see the module docstring); ``turbulence`` one of TURBULENCE_CASES."""
    if turbulence not in TURBULENCE_CASES:
        raise ValueError(f"turbulence must be one of {TURBULENCE_CASES}, got {turbulence!r}")
    p0 = np.array([0.0, 0.0, HOVER_Z_M])
    turb = light_turbulence(wind_m_s) if turbulence == "light" else TurbulenceConfig()
    cfg = TwinConfig(robot=robot, p_IB0_m=tuple(p0), aerodynamics=True, wind_ramp_s=ramp_s,
                     wind=WindConfig(mean_m_s=(wind_m_s, 0.0, 0.0), turbulence=turb))
    twin = build_twin(cfg, seed=seed, jammed=jammed, flight=FlightController(FlightControllerConfig.for_robot(robot)))
    twin.set_command(jam=jammed)
    w_max = robot.vehicle.rotor_speed_max_rad_s
    e_p, e_a, sat, lost = [], [], [], None
    for _ in range(int(round(hover_s / TICK_S))):
        try:
            s = twin.step(TICK_S)
        except SimulationError as exc:
            lost = f"diverged at t = {twin.time_s:.2f} s: {exc}"
            break
        v = s.vehicle
        ep, tilt = float(np.linalg.norm(v.p_IB - p0)), math.degrees(math.acos(min(1.0, max(-1.0, v.R_IB[2, 2]))))
        if not (ep < 1.0 and tilt < 60.0):
            lost = f"lost at t = {s.t_s:.2f} s (|e_p| {ep:.2f} m, tilt {tilt:.0f} deg)"
            break
        if s.t_s >= measure_from_s - 1e-9:
            e_p.append(ep)
            e_a.append(math.degrees(float(np.max(np.abs(rpy_from_matrix(v.R_IB))))))
            w = twin.command.rotor_speed_cmd_rad_s
            sat.append(bool(np.any(w <= 1e-6) or np.any(w >= w_max - 1e-6)))
    return {
        "wind_m_s": wind_m_s, "turbulence": turbulence, "jammed": jammed, "lost": lost,
        "max_position_error_cm": None if lost else round(100 * max(e_p), 2),
        "max_attitude_error_deg": None if lost else round(max(e_a), 2),
        "saturated_fraction": None if lost else round(float(np.mean(sat)), 4),
    }


def ground_effect(robot: RobotParams = PAPER_ROBOT, hub_heights_radii: tuple[float, ...] = HUB_HEIGHTS_RADII,
                  ) -> list[dict]:
    """Mean thrust factor on the stand at each hub height against the Cheeseman-Bennett ratio."""
    R, cap = robot.aero.rotor_radius_m, robot.aero.ground_effect_cap_radii
    geometry = rotor_geometry(robot.vehicle)
    hub_dz = float(np.mean(geometry.p_BR[:, 2]))
    axis_cos = np.abs(geometry.z_B[:, 2])  # level vehicle: each rotor's axis against the floor's normal
    rows = []
    for h in hub_heights_radii:
        z = h * R
        twin = build_twin(TwinConfig(robot=robot, p_IB0_m=(0.0, 0.0, z - hub_dz), on_stand=True, aerodynamics=True),
                          hover=False)
        twin.set_command(rotor_speed_cmd_rad_s=twin.hover_rotor_speeds())
        twin.step(0.3)
        f = []
        for _ in range(100):
            twin.step(0.005, observe=False)
            f.append(float(np.mean(twin.aero.telemetry().thrust_factor)))
        along_axis = [float(ground_effect_ratio(z / c, R, cap, 0.0, 1.0)) for c in axis_cos]
        rows.append({"hub_height_radii": h, "thrust_ratio": round(float(np.mean(f)), 5),
                     "cheeseman_bennett": round(float(np.mean(along_axis)), 5),
                     "cheeseman_bennett_at_hub_height": round(float(ground_effect_ratio(z, R, cap, 0.0, 1.0)), 5)})
    return rows


def run(seed: int = 0, robot: RobotParams = PAPER_ROBOT, *, winds_m_s: tuple[float, ...] = WINDS_M_S,
        hover_s: float = HOVER_S, ramp_s: float = RAMP_S, measure_from_s: float = MEASURE_FROM_S,
        hub_heights_radii: tuple[float, ...] = HUB_HEIGHTS_RADII) -> dict:
    """The report (module docstring); the keywords give a smaller configuration (tests), the defaults are the
    experiment."""
    if not 0.0 <= measure_from_s < hover_s:
        raise ValueError(f"measure_from_s must be in [0, hover_s = {hover_s:g}) s, got {measure_from_s:g}")
    timing = {"hover_s": hover_s, "ramp_s": ramp_s, "measure_from_s": measure_from_s}
    cases = [hover_in_wind(w, j, seed, robot, turbulence=turb, **timing)
             for turb in TURBULENCE_CASES for j in (True, False) for w in winds_m_s]
    held = {}
    for turb in TURBULENCE_CASES:
        held[HELD_KEYS[turb]] = {}
        for j, name in ((True, "jammed"), (False, "unjammed")):
            ok = [c["wind_m_s"] for c in cases if c["turbulence"] == turb and c["jammed"] == j and c["lost"] is None
                  and c["max_position_error_cm"] <= 100 * HELD_M]
            held[HELD_KEYS[turb]][name] = max(ok) if ok else None
    return {"experiment": "wind", "seed": seed, "hover_s": hover_s, "ramp_s": ramp_s,
            "measured_from_s": measure_from_s, "cases": cases, **held,
            "ground_effect": ground_effect(robot, hub_heights_radii)}


def passed(report: dict) -> bool:
    return all(abs(r["thrust_ratio"] / r["cheeseman_bennett"] - 1.0) <= 0.01 for r in report["ground_effect"])


def render(report: dict) -> str:
    rows = []
    for c in report["cases"]:
        layer = "jammed" if c["jammed"] else "unjammed"
        what = c["lost"] or (f"{c['max_position_error_cm']:.1f} cm, {c['max_attitude_error_deg']:.1f} deg, "
                             f"saturated {100 * c['saturated_fraction']:.0f} %")
        rows.append((f"{c['wind_m_s']:4.1f} m/s {TURBULENCE_LABELS[c['turbulence']]}, {layer}", "-", what))
    for turb in TURBULENCE_CASES:
        for name, v in report[HELD_KEYS[turb]].items():
            rows.append((f"largest wind held within 5 cm ({TURBULENCE_LABELS[turb]}, {name})", "-",
                         "none" if v is None else f"{v:g} m/s"))
    for r in report["ground_effect"]:
        rows.append((f"ground effect z = {r['hub_height_radii']:g} R", f"{r['cheeseman_bennett']:.4f}",
                     f"{r['thrust_ratio']:.4f}"))
    return render_rows("Station keeping in wind (light turbulence, steady) and ground effect (twin in air)", rows,
                       header=("case", "model", "twin"))


def plots(report: dict, folder: Path) -> list[Path]:
    """One PNG per curve of ``report`` into ``folder`` (made if missing): the largest position error, the
    largest attitude error and the saturated fraction against the wind (jammed and unjammed; a lost flight
    is left out of its curve and marked at the axis), and the ground effect (twin against Cheeseman-Bennett).
    Returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    curves = (("max_position_error_cm", "largest position error (cm)", "wind_position_error.png"),
              ("max_attitude_error_deg", "largest attitude error (deg)", "wind_attitude_error.png"),
              ("saturated_fraction", "ticks with a rotor at its limit (fraction)", "wind_saturation.png"))
    for key, label, name in curves:
        fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=100)
        styles = {("light", True): "o-", ("light", False): "s--", ("none", True): "^-", ("none", False): "v--"}
        for (turb, jammed), style in styles.items():
            what = f"{'jammed' if jammed else 'unjammed'}, {TURBULENCE_LABELS[turb]}"
            cs = [c for c in report["cases"] if c["jammed"] == jammed and c["turbulence"] == turb]
            ok = [c for c in cs if c["lost"] is None]
            if ok:
                ax.plot([c["wind_m_s"] for c in ok], [c[key] for c in ok], style, label=what)
            lost = [c["wind_m_s"] for c in cs if c["lost"] is not None]
            if lost:
                ax.plot(lost, [0.0] * len(lost), "x", color="red" if turb == "light" else "darkorange",
                        label=f"lost ({what})")
        if key == "max_position_error_cm":
            ax.axhline(100 * HELD_M, color="grey", lw=0.8, ls=":", label="5 cm")
        ax.set_xlabel("mean wind (m/s)")
        ax.set_ylabel(label)
        ax.set_title(f"Station keeping in wind, last {report['hover_s'] - report['measured_from_s']:g} s")
        ax.grid(True, alpha=0.3)
        ax.legend()
        out.append(_save(fig, folder / name, plt))
    ge = report["ground_effect"]
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=100)
    ax.plot([r["hub_height_radii"] for r in ge], [r["cheeseman_bennett"] for r in ge], "-", label="Cheeseman-Bennett")
    ax.plot([r["hub_height_radii"] for r in ge], [r["thrust_ratio"] for r in ge], "o", label="twin")
    ax.set_xlabel("hub height above the floor (rotor radii)")
    ax.set_ylabel("thrust / thrust out of ground effect")
    ax.set_title("Ground effect on the stand")
    ax.grid(True, alpha=0.3)
    ax.legend()
    out.append(_save(fig, folder / "wind_ground_effect.png", plt))
    return out


def _save(fig, path: Path, plt) -> Path:
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)
    return path
