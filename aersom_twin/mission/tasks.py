"""Task parts of the mission format for the paper's manipulation experiments (issue 8): the scene
``task`` (transmission line, wind-turbine blade, hole with nut), the line disturbances (thrust-gauge
pushes, servo pulls through a pulley, vertical pulls to ruler marks), the per-seed perception
error on the hole position, and the task metrics (line disturbance response and attitude-error
distributions, blade contact attitude against the surface normal, peg-in-hole insertion and
tightening), computed from the recorded rows only so replay reproduces them.

The dataclasses import only the standard library and ``mission._spec`` (``mission.format``
imports them into its unions); the functions import numpy, geometry, interfaces, params and
(lazily) ``sim.task_objects`` to build the scene objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from aersom_twin.mission._spec import spec

Vec3 = tuple[float, float, float]
_P = dict(items_min=[-100.0] * 3, items_max=[100.0] * 3, unit="m")


# ----------------------------------------------------------------------------- scene tasks


@dataclass(frozen=True, kw_only=True)
class LineTask:
    """The tensioned 9 mm transmission line (cable body chain) between two supports; the far end runs
    over a tensioner pulley holding ``tension_n``."""

    kind: Literal["transmission_line"] = spec(doc="task kind")
    start_m: Vec3 = spec(doc="fixed support end of the line", **_P)
    end_m: Vec3 = spec(doc="tensioner end of the line", **_P)
    tension_n: float = spec(doc="line tension (the paper gives none)", default=80.0, exclusive_minimum=0.0,
                            maximum=2000.0, unit="N")
    mass_per_m_kg: float = spec(doc="line mass per metre", default=0.25, exclusive_minimum=0.0, maximum=5.0, unit="kg/m")
    segments: int = spec(doc="cable bodies", default=16, minimum=4, maximum=60)


@dataclass(frozen=True, kw_only=True)
class BladeTask:
    """The wind-turbine blade of the perception assets as a static mesh (STL in I, metres)."""

    kind: Literal["blade"] = spec(doc="task kind")
    mesh: str = spec(doc="blade STL, relative to the mission file", default="../web_assets/blade.stl")


@dataclass(frozen=True, kw_only=True)
class PegHoleTask:
    """The 35.6 mm hole with the ~8 deg inclined upper surface and the M18 nut at its bottom; the bolt
    rides in the bolt installer. The approach targets of the mission are what perception reports:
    the run shifts them by a horizontal perception error drawn from the seed (sigma per axis)."""

    kind: Literal["peg_hole"] = spec(doc="task kind")
    position_m: Vec3 = spec(doc="true hole centre (bore axis at its top edge)", **_P)
    perception_error_sigma_m: float = spec(doc="std of the perceived hole position, per horizontal axis",
                                           default=0.004, minimum=0.0, maximum=0.05, unit="m")


Task = LineTask | BladeTask | PegHoleTask


# ----------------------------------------------------------------------------- line disturbances


@dataclass(frozen=True, kw_only=True)
class LinePushes:
    """Thrust-gauge pushes on the line (fig_Exp3_Snapshot(b)): ``force_n`` (+- ``force_jitter`` relative,
    drawn from the seed: a hand-held gauge) at ``times_s``, on the segment nearest ``point_m``."""

    kind: Literal["line_pushes"] = spec(doc="disturbance kind")
    times_s: tuple[float, ...] = spec(doc="push start times", min_items=1, minimum=0.0, unit="s")
    force_n: Vec3 = spec(doc="nominal push force in I", default=(15.0, 0.0, 0.0), items_min=[-200.0] * 3,
                         items_max=[200.0] * 3, unit="N")
    force_jitter: float = spec(doc="relative std of each push's magnitude", default=0.1, minimum=0.0, maximum=0.5)
    duration_s: float = spec(doc="push length", default=0.4, exclusive_minimum=0.0, maximum=10.0, unit="s")
    ramp_s: float = spec(doc="on/off ramp", default=0.1, minimum=0.0, maximum=5.0, unit="s")
    point_m: Vec3 = spec(doc="where along the line the gauge pushes", **_P)


@dataclass(frozen=True, kw_only=True)
class LineServoPulls:
    """Horizontal pulls through a fixed pulley by a servo turning half a turn and back (fig_Exp3_2(a)):
    ``count`` pulls every ``period_s`` from ``start_s``, each rising to ``force_n`` and released."""

    kind: Literal["line_servo_pulls"] = spec(doc="disturbance kind")
    start_s: float = spec(doc="first pull", minimum=0.0, unit="s")
    count: int = spec(doc="number of pulls", default=10, minimum=1, maximum=100)
    period_s: float = spec(doc="pull period", default=3.0, exclusive_minimum=0.0, maximum=600.0, unit="s")
    force_n: Vec3 = spec(doc="peak pull force in I (torque-locked servo: mild)", default=(8.0, 0.0, 0.0),
                         items_min=[-200.0] * 3, items_max=[200.0] * 3, unit="N")
    rise_s: float = spec(doc="half-turn time of the servo (pull and release each)", default=0.6,
                         exclusive_minimum=0.0, maximum=10.0, unit="s")
    point_m: Vec3 = spec(doc="where the pulley cable holds the line", **_P)


@dataclass(frozen=True, kw_only=True)
class LineVerticalPulls:
    """Manual vertical pulls to ruler marks (fig_Exp3_2(b)): 5 cm once, 10 cm four times, 16 cm nine
    times by default, each mark +- ``mark_error_m`` (drawn from the seed). The force of a pull is the
    one that deflects the bare line to the mark at that point (T (1/a + 1/b) d); pulled fast and
    released fast."""

    kind: Literal["line_vertical_pulls"] = spec(doc="disturbance kind")
    start_s: float = spec(doc="first pull", minimum=0.0, unit="s")
    marks_m: tuple[float, ...] = spec(doc="pull depths in order", default=(0.05,) + (0.10,) * 4 + (0.16,) * 9,
                                      min_items=1, minimum=0.0, maximum=0.5, unit="m")
    mark_error_m: float = spec(doc="std of reaching a mark by hand", default=0.01, minimum=0.0, maximum=0.05, unit="m")
    period_s: float = spec(doc="pull period", default=1.5, exclusive_minimum=0.0, maximum=600.0, unit="s")
    pull_s: float = spec(doc="pulled-down time", default=0.4, exclusive_minimum=0.0, maximum=60.0, unit="s")
    ramp_s: float = spec(doc="pull / release ramp (released fast)", default=0.08, minimum=0.0, maximum=5.0, unit="s")
    point_m: Vec3 = spec(doc="where along the line it is pulled", **_P)


LINE_DISTURBANCES = (LinePushes, LineServoPulls, LineVerticalPulls)


# ----------------------------------------------------------------------------- task metrics


@dataclass(frozen=True, kw_only=True)
class LineResponse:
    """Vehicle response to the line disturbances: after each disturbance event, the peak position
    deviation (cm, per axis and norm, from the pre-event reference error) and the convergence time
    (s until the deviation, norm and x alone, stays within ``band_m``); and the attitude-error distribution (deg:
    quantiles, mean, std, for violin plots) in ``window_s``."""

    kind: Literal["line_response"] = spec(doc="metric kind")
    name: str = spec(doc="metric key suffix: reported as line_response_<name>", pattern=r"[A-Za-z0-9_]+")
    events: Literal["pushes", "servo_pulls", "vertical_pulls", "all"] = spec(
        doc="which line disturbances are responded to", default="all")
    window_s: tuple[float, float] = spec(doc="[start, end] of the attitude-error distribution",
                                         items_min=[0.0, 0.0], items_max=[36000.0, 36000.0], unit="s")
    response_s: float = spec(doc="time after each event searched for the peak and convergence", default=6.0,
                             exclusive_minimum=0.0, maximum=600.0, unit="s")
    band_m: float = spec(doc="convergence band around the pre-event position", default=0.01,
                         exclusive_minimum=0.0, maximum=1.0, unit="m")


@dataclass(frozen=True, kw_only=True)
class BladeContact:
    """Per approach/hold_contact trial: end-effector attitude error against the surface normal (angle
    between z_E and -n, deg: distribution while in contact and at the end), vehicle position
    tracking error (cm) and contact force (N)."""

    kind: Literal["blade_contact"] = spec(doc="metric kind")
    max_normal_error_deg: float = spec(doc="success: final end-effector error below", default=5.0,
                                       exclusive_minimum=0.0, maximum=90.0, unit="deg")


@dataclass(frozen=True, kw_only=True)
class PegInHole:
    """Inserted (bolt tip inside the bore at the end of the approach), insertion lateral error (mm, bolt
    tip to the true bore axis), tightened turns (bolt advance into the nut past the end's seated
    depth in the countersink / pitch), success (inserted and at least ``min_turns``)."""

    kind: Literal["peg_in_hole"] = spec(doc="metric kind")
    min_turns: float = spec(doc="success: tightened at least this many turns", default=4.0,
                            exclusive_minimum=0.0, maximum=20.0)


TASK_METRICS = (LineResponse, BladeContact, PegInHole)


# ----------------------------------------------------------------------------- run-time helpers


def scene_objects(mission, base_dir: str) -> tuple:
    """The sim objects of the mission's task (empty without one)."""
    from pathlib import Path

    from aersom_twin.sim.task_objects import PegHole, TransmissionLine, blade_scene_mesh

    t = getattr(mission.scene, "task", None)
    if t is None:
        return ()
    if isinstance(t, LineTask):
        return (TransmissionLine(p_start_I_m=t.start_m, p_end_I_m=t.end_m, tension_n=t.tension_n,
                                 mass_per_m_kg=t.mass_per_m_kg, n_segments=t.segments),)
    if isinstance(t, BladeTask):
        return (blade_scene_mesh((Path(base_dir) / t.mesh).resolve()),)
    return (PegHole(p_I_m=t.position_m),)


def perception_error_m(mission, seed: int):
    """(3,) horizontal error of the perceived hole position for this seed (zeros without a peg task)."""
    import numpy as np

    t = getattr(mission.scene, "task", None)
    if not isinstance(t, PegHoleTask):
        return np.zeros(3)
    rng = np.random.default_rng([seed, 8])
    e = rng.normal(0.0, t.perception_error_sigma_m, 2)
    return np.array([e[0], e[1], 0.0])


def perceived_mission(mission, seed: int):
    """The mission with its approach targets (and go-to points, planned from the same perceived
    hole) where perception puts them (peg task: shifted by ``perception_error_m``); unchanged
    otherwise."""
    import numpy as np

    err = perception_error_m(mission, seed)
    if not np.any(err):
        return mission
    phases = []
    for ph in mission.phases:
        if ph.type == "approach":
            p = tuple(float(x) for x in np.asarray(ph.target.point_m) + err)
            ph = replace(ph, target=replace(ph.target, point_m=p))
        elif ph.type == "goto":  # positions planned from the perceived hole move with it
            ph = replace(ph, position_m=tuple(float(x) for x in np.asarray(ph.position_m) + err))
        phases.append(ph)
    return replace(mission, phases=tuple(phases))


def _line(mission):
    from aersom_twin.sim.task_objects import TransmissionLine

    t = mission.scene.task
    if not isinstance(t, LineTask):
        raise ValueError("line disturbances need scene.task kind 'transmission_line'")
    return TransmissionLine(p_start_I_m=t.start_m, p_end_I_m=t.end_m, tension_n=t.tension_n,
                            mass_per_m_kg=t.mass_per_m_kg, n_segments=t.segments)


def expand_line_disturbance(i: int, d, mission, seed: int) -> list:
    """(label, ExternalForce) on the line's segment bodies; random parts from stream [seed, 8, i]."""
    import numpy as np

    from aersom_twin.interfaces import ExternalForce

    line = _line(mission)
    k = line.nearest_segment(d.point_m)
    body = line.segment_body(k)
    mid = np.array([0.0, 0.0, line.segment_length_m() / 2])
    rng = np.random.default_rng([seed, 8, i])
    out = []
    if isinstance(d, LinePushes):
        for j, t0 in enumerate(d.times_s):
            s = max(0.0, 1.0 + d.force_jitter * float(rng.standard_normal()))
            out.append((f"line push {i}.{j}", ExternalForce(force_I_n=s * np.asarray(d.force_n, float), point_B_m=mid,
                                                          start_s=t0, duration_s=d.duration_s, ramp_s=d.ramp_s, body=body)))
    elif isinstance(d, LineServoPulls):
        for j in range(d.count):
            t0 = d.start_s + j * d.period_s
            out.append((f"line servo pull {i}.{j}", ExternalForce(force_I_n=np.asarray(d.force_n, float), point_B_m=mid,
                                                                start_s=t0, duration_s=2 * d.rise_s, ramp_s=d.rise_s, body=body)))
    else:
        kk = line.lateral_stiffness_n_m(k)
        for j, mark in enumerate(d.marks_m):
            depth = max(0.0, mark + d.mark_error_m * float(rng.standard_normal()))
            t0 = d.start_s + j * d.period_s
            out.append((f"line vertical pull {i}.{j} to {depth * 100:.1f} cm",
                        ExternalForce(force_I_n=np.array([0.0, 0.0, -kk * depth]), point_B_m=mid, start_s=t0,
                                      duration_s=d.pull_s + 2 * d.ramp_s, ramp_s=d.ramp_s, body=body)))
    return out


# ----------------------------------------------------------------------------- metrics


def _quantiles(x) -> dict:
    import numpy as np

    x = np.asarray(x, float)
    if x.size == 0:
        return {"n": 0}
    q = np.quantile(x, [0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0])
    return {"n": int(x.size), "mean": float(x.mean()), "std": float(x.std()),
            "quantiles": dict(zip(("min", "q05", "q25", "median", "q75", "q95", "max"), (float(v) for v in q)))}


def line_response(met: LineResponse, mission, rows: dict, errors=None) -> dict:
    import numpy as np

    from aersom_twin.mission.metrics import pose_errors

    t, e_p, e_rpy = errors() if errors else pose_errors(rows.get("/state", []), rows.get("/command", []))
    prefix = {"pushes": "line push", "servo_pulls": "line servo pull", "vertical_pulls": "line vertical pull",
              "all": "line"}[met.events]
    events = [e for e in rows.get("/events", []) if e["kind"] == "disturbance" and e["detail"].startswith(prefix)]
    resp = []
    for ev in events:
        t0 = ev["t_s"]
        pre = (t >= t0 - 0.5) & (t < t0)
        post = (t >= t0) & (t <= t0 + met.response_s)
        if not pre.any() or not post.any():
            continue
        base = e_p[pre].mean(axis=0)
        dev = e_p[post] - base
        norm = np.linalg.norm(dev, axis=1)
        i_pk = int(np.argmax(norm))
        out_band = np.nonzero(norm > met.band_m)[0]
        conv = float(t[post][out_band[-1]] - t0) if out_band.size else 0.0
        settled = bool(out_band.size == 0 or out_band[-1] < norm.size - 1)
        out_x = np.nonzero(np.abs(dev[:, 0]) > met.band_m)[0]  # the paper reads e_x (fig_Exp3(b))
        conv_x = float(t[post][out_x[-1]] - t0) if out_x.size else 0.0
        resp.append({"event": ev["detail"].split(":")[0], "t_s": t0,
                     "peak_cm": {"x": float(np.abs(dev[:, 0]).max() * 100), "y": float(np.abs(dev[:, 1]).max() * 100),
                                 "z": float(np.abs(dev[:, 2]).max() * 100), "norm": float(norm[i_pk] * 100)},
                     "convergence_s": conv, "convergence_x_s": conv_x, "settled": settled})
    a, b = met.window_s
    sel = (t >= a) & (t <= b)
    att = np.degrees(e_rpy[sel]) if sel.any() else np.zeros((0, 3))
    att_norm = np.degrees(np.linalg.norm(e_rpy[sel], axis=1)) if sel.any() else np.zeros(0)
    pos = np.linalg.norm(e_p[sel], axis=1) * 100 if sel.any() else np.zeros(0)
    summary = {}
    if resp:
        summary = {"mean_peak_cm": float(np.mean([r["peak_cm"]["norm"] for r in resp])),
                   "max_peak_cm": float(np.max([r["peak_cm"]["norm"] for r in resp])),
                   "mean_convergence_s": float(np.mean([r["convergence_s"] for r in resp])),
                   "mean_peak_x_cm": float(np.mean([r["peak_cm"]["x"] for r in resp])),
                   "mean_convergence_x_s": float(np.mean([r["convergence_x_s"] for r in resp])),
                   "events": len(resp)}
    # the run held the line through the whole window (a run that ended inside it would put its
    # divergence into the distribution)
    complete = bool(t.size) and float(t[-1]) >= b - 0.01  # within two 5 ms ticks of the window's end
    return {"responses": resp, "summary": summary, "window_complete": complete,
            "attitude_error_deg": {"roll": _quantiles(att[:, 0]), "pitch": _quantiles(att[:, 1]), "yaw": _quantiles(att[:, 2]),
                                   "norm": _quantiles(att_norm)},
            "position_error_cm": _quantiles(pos)}


def _phase_windows(mission, rows, types: tuple[str, ...]) -> list[tuple[int, float, float, str]]:
    out, start = [], {}
    for ev in rows.get("/events", []):
        i = ev["phase_index"]
        if i < 0 or i >= len(mission.phases) or mission.phases[i].type not in types:
            continue
        if ev["kind"] == "phase_start":
            start[i] = ev["t_s"]
        elif ev["kind"] == "phase_end" and i in start:
            out.append((i, start.pop(i), ev["t_s"], ev["detail"]))
    for i, t0 in start.items():  # a phase the run ended in
        last = rows["/state"][-1]["t_s"] if rows.get("/state") else t0
        out.append((i, t0, last, "unfinished"))
    return sorted(out, key=lambda w: w[1])


def blade_contact(met: BladeContact, mission, rows: dict, errors=None) -> dict:
    import numpy as np

    from aersom_twin.geometry import matrix_from_quat
    from aersom_twin.mission.metrics import pose_errors

    st = rows.get("/state", [])
    ts = np.array([r["t_s"] for r in st])
    t, e_p, _ = errors() if errors else pose_errors(st, rows.get("/command", []))
    trials, normal = [], None
    holds = _phase_windows(mission, rows, ("approach", "hold_contact"))
    approach_of: dict[int, int] = {}
    last_app = None
    for i, ph in enumerate(mission.phases):
        if ph.type == "approach":
            last_app = i
        elif ph.type == "hold_contact" and last_app is not None:
            approach_of[i] = last_app
    for i, t0, t1, detail in holds:
        if mission.phases[i].type != "hold_contact":
            continue
        tgt = mission.phases[approach_of[i]].target
        normal = np.asarray(tgt.normal, float) / np.linalg.norm(tgt.normal)
        sel = (ts >= t0 - 1e-9) & (ts <= t1 + 1e-9)
        ang, force = [], []
        for r in (st[k] for k in np.nonzero(sel)[0]):
            z = matrix_from_quat(np.asarray(r["q_IE"]))[:, 2]
            ang.append(math.degrees(math.acos(max(-1.0, min(1.0, float(-z @ normal))))))
            force.append(float(np.linalg.norm(r["contact_force_I_n"])))
        pe = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        final = ang[-1] if ang else float("nan")
        trials.append({"phase_index": i, "phase": mission.phases[i].name or "hold_contact", "completed": detail == "ok",
                       "normal_error_deg": _quantiles(ang), "final_normal_error_deg": final,
                       "within_limit": bool(ang) and final < met.max_normal_error_deg,
                       "contact_force_n": _quantiles(force),
                       "vehicle_position_error_cm": _quantiles(np.linalg.norm(e_p[pe], axis=1) * 100 if pe.any() else [])})
    n_hold = sum(1 for p in mission.phases if p.type == "hold_contact")
    return {"trials": trials, "contacts_planned": n_hold,
            "contacts_within_limit": sum(1 for x in trials if x["within_limit"] and x["completed"]),
            "all_within_limit": len(trials) == n_hold and all(x["within_limit"] and x["completed"] for x in trials)}


def peg_in_hole(met: PegInHole, mission, rows: dict) -> dict:
    import numpy as np

    from aersom_twin.geometry import matrix_from_quat
    from aersom_twin.sim.task_objects import PegHole

    task = mission.scene.task
    hole = PegHole(p_I_m=task.position_m)
    st = rows.get("/state", [])
    if not st:
        return {"inserted": False, "success": False}
    ts = np.array([r["t_s"] for r in st])
    axis = np.array([0.0, 0.0, 1.0])
    p_h = np.asarray(task.position_m, float)
    p_face = p_h - hole.bore_depth_m * axis

    def tip(r):
        R = matrix_from_quat(np.asarray(r["q_IE"]))
        return np.asarray(r["p_IE"]) + hole.bolt_length_m * R[:, 2], R[:, 2]

    tips = np.array([tip(r)[0] for r in st])
    apps = [w for w in _phase_windows(mission, rows, ("approach",))]
    t_end_app = apps[-1][2] if apps else ts[-1]
    k = int(np.searchsorted(ts, t_end_app - 1e-9))
    k = min(k, len(st) - 1)
    rel = tips[k] - p_h
    lateral = float(np.linalg.norm(rel[:2]))
    depth_below_edge = -float(rel @ axis)
    inserted = bool(depth_below_edge > 0.5 * hole.bore_depth_m and lateral < hole.hole_diameter_m / 2)
    u = tip(st[k])[1]
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(-u @ axis)))))
    adv = -(tips - p_face) @ axis  # depth of the tip below the nut face
    lat_all = np.linalg.norm((tips - p_face)[:, :2], axis=1)
    # on the nut's axis (within the flank overlap, 1 mm margin for contact and constraint give) and
    # past the end's seated depth in the countersink: only the thread takes it there
    in_thread = lat_all < hole.thread_overlap_m + 0.001
    seated = hole.seated_depth_m()
    turns = float(max(0.0, adv[in_thread].max() - seated) / hole.thread_pitch_m) if in_thread.any() else 0.0
    lat_end = float(lat_all[-1])
    spindle = np.array([r["spindle_angle_rad"] for r in st])
    ok = bool(inserted and turns >= met.min_turns)
    return {"inserted": inserted, "insertion_lateral_error_mm": lateral * 1000, "insertion_depth_mm": depth_below_edge * 1000,
            "insertion_tilt_deg": tilt, "tightened_turns": turns, "final_lateral_to_nut_axis_mm": lat_end * 1000,
            "spindle_turns": float((spindle.max() - spindle.min()) / (2 * math.pi)),
            "success": ok}


def compute_task_metric(met, mission, rows: dict, errors=None) -> tuple[str, dict]:
    """``errors()``: the rows' (t, e_p, e_rpy) of ``metrics.pose_errors`` (computed once by the caller)."""
    if isinstance(met, LineResponse):
        return f"line_response_{met.name}", line_response(met, mission, rows, errors)
    if isinstance(met, BladeContact):
        return "blade_contact", blade_contact(met, mission, rows, errors)
    return "peg_in_hole", peg_in_hole(met, mission, rows)


__all__ = ["BladeContact", "BladeTask", "LINE_DISTURBANCES", "LineResponse", "LineServoPulls", "LineTask",
           "LinePushes", "LineVerticalPulls", "PegHoleTask", "PegInHole", "TASK_METRICS", "Task",
           "compute_task_metric", "expand_line_disturbance", "perceived_mission", "perception_error_m", "scene_objects"]
