"""Robust flight test (fig_Exp1, Table_Exp1) reproduced on the twin.

Hover at a point from an initial offset; during [28, 47] s the rotary mechanism moves
0 -> -45 deg -> 45 deg -> 0 (servo profile at 0.48 rad/s); during [50.6, 69] s a wire on the
landing gear is pulled three times at random (seeded) so the vehicle rolls by about 10 deg;
quiet until 77 s. The report is Table_Exp1 (max / mean / std of the absolute pose errors over
the intervals I..V) beside the paper's, the same run without the estimator and without the
coupling model (same seed, same pulls), and the estimator's peak force against the pull's.

Pieces:
  ``robust_flight_schedule(rng)``  the timeline (rotary targets, pulls) as plain data, shared with
                                   missions/robust_flight.yaml (it lives in mission.robust_flight);
  ``table_exp1(t_s, e_p_I_m, e_rpy_rad)``  Table_Exp1 from recorded arrays (pure; mission.robust_flight);
  ``fly(schedule, controller_config, seed)``  one run on the twin -> time series.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from aersom_twin.control.flight import FlightController, FlightControllerConfig
from aersom_twin.experiments import render_rows
from aersom_twin.geometry import rpy_from_matrix
from aersom_twin.interfaces import FlightReference
from aersom_twin.mission.robust_flight import (
    AXES,
    INTERVALS_S,
    RobustFlightSchedule,
    RobustFlightScheduleConfig,
    robust_flight_schedule,
    table_exp1,
)
from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.sim import SimulationError, TwinConfig, build_twin

# Table_Exp1 of the paper (cm, deg), intervals of its note (INTERVALS_S).
_PAPER_ROWS = {
    "max": {
        "I": (16.98, 30.43, 2.52, 9.44, 10.46, 3.17),
        "II": (16.98, 10.12, 2.27, 4.16, 10.46, 2.24),
        "III": (4.38, 9.65, 2.04, 4.30, 2.57, 3.17),
        "IV": (12.75, 30.43, 2.52, 9.44, 5.47, 2.69),
        "V": (1.84, 2.20, 0.49, 1.97, 1.04, 1.69),
    },
    "mean": {
        "I": (2.77, 4.74, 0.48, 1.96, 1.51, 1.00),
        "II": (2.67, 2.77, 0.60, 1.53, 1.99, 0.81),
        "III": (1.51, 1.90, 0.45, 1.02, 0.80, 1.22),
        "IV": (4.91, 12.12, 0.47, 4.15, 2.12, 1.18),
        "V": (0.81, 1.08, 0.14, 1.25, 0.51, 0.90),
    },
    "std": {
        "I": (2.75, 5.82, 0.48, 1.94, 1.92, 0.73),
        "II": (2.81, 2.27, 0.57, 1.16, 2.64, 0.61),
        "III": (1.10, 1.83, 0.40, 0.87, 0.61, 0.91),
        "IV": (3.28, 7.45, 0.47, 2.45, 1.57, 0.72),
        "V": (0.47, 0.57, 0.12, 0.35, 0.30, 0.43),
    },
}
PAPER_TABLE_EXP1 = {
    iv: {stat: dict(zip(AXES, _PAPER_ROWS[stat][iv])) for stat in ("max", "mean", "std")} for iv in INTERVALS_S
}


# ----------------------------------------------------------------------------- one run
LOST_POSITION_M = 1.0  # a flight test is stopped (crash) beyond 1 m from the point or 60 deg tilt
LOST_TILT_DEG = 60.0

def fly(schedule: RobustFlightSchedule, controller_config: FlightControllerConfig, seed: int, record_hz: float = 100.0,
        robot: RobotParams = PAPER_ROBOT, aerodynamics: bool = False) -> dict:
    """Fly the schedule on a twin of ``robot`` (in calm air from a settled start with ``aerodynamics``,
    else in vacuum); returns time series (numpy arrays): ``t_s``,
    ``e_p_I_m`` (N, 3), ``e_rpy_rad`` (N, 3), ``eta_rad``, ``ext_wrench_B`` (N, 6) ground truth,
    ``ctrl`` = the controller log (200 Hz: wrench_e_hat_B, e_p_B, ...), ``wall_s``, ``diverged``."""
    cap = int(schedule.duration_s * controller_config.rate_hz) + 10
    ctrl = FlightController(replace(controller_config, log_capacity=cap))
    # with the loop at build, build_twin settles the start in air (nothing to settle in vacuum)
    twin = build_twin(TwinConfig(robot=robot, p_IB0_m=tuple(schedule.start_point_I_m), aerodynamics=aerodynamics),
                      seed=seed, flight=ctrl)
    ref = FlightReference(p_IB_d=schedule.hover_point_I_m.copy())
    twin.set_flight_reference(ref)
    for pull in schedule.pulls:
        twin.add_disturbance(pull)
    targets = list(schedule.rotary_targets)
    dt_rec = 1.0 / record_hz
    n = int(round(schedule.duration_s * record_hz))
    t = np.zeros(n + 1)
    e_p = np.zeros((n + 1, 3))
    e_rpy = np.zeros((n + 1, 3))
    eta = np.zeros(n + 1)
    W_ext = np.zeros((n + 1, 6))
    R_d_T = ref.R_IB_d.T
    diverged = None
    t_wall = time.perf_counter()
    t_cpu = time.process_time()
    k_done = 0
    cos_lost = math.cos(math.radians(LOST_TILT_DEG))
    for k in range(n + 1):
        if k:
            while targets and targets[0][0] <= twin.time_s + 1e-9:
                twin.set_command(eta_target_rad=targets.pop(0)[1])
            try:
                twin.step(dt_rec, observe=False)  # the few quantities below, not the whole TwinState
            except SimulationError as exc:
                diverged = str(exc)
                break
        pose = twin.vehicle_pose()
        t[k] = twin.time_s
        e_p[k] = pose.p_IB - ref.p_IB_d
        e_rpy[k] = rpy_from_matrix(R_d_T @ pose.R_IB)
        eta[k] = twin.eta_rad
        W_ext[k] = twin.external_wrench_B()
        k_done = k + 1
        ex, ey, ez = e_p[k].tolist()
        r22 = float(pose.R_IB[2, 2])
        if math.sqrt(ex * ex + ey * ey + ez * ez) > LOST_POSITION_M or r22 < cos_lost:
            diverged = (f"lost control at t = {t[k]:.2f} s (|e_p| {np.linalg.norm(e_p[k]):.2f} m, "
                        f"tilt {math.degrees(math.acos(max(-1.0, min(1.0, r22)))):.0f} deg)")
            break
    wall = time.perf_counter() - t_wall
    cpu = time.process_time() - t_cpu
    sl = slice(0, k_done)
    return {
        "t_s": t[sl], "e_p_I_m": e_p[sl], "e_rpy_rad": e_rpy[sl], "eta_rad": eta[sl], "ext_wrench_B": W_ext[sl],
        "ctrl": ctrl.log.arrays(), "wall_s": wall, "cpu_s": cpu, "sim_s": float(t[k_done - 1]), "diverged": diverged,
    }


SMOOTH_S = 0.5  # moving-average window of the reported estimated force


def _estimator_figures(run: dict, interval: tuple[float, float]) -> dict:
    """Peak applied pull force (ground truth) and peak estimated external force in ``interval``."""
    a, b = interval
    t = run["t_s"]
    sel = (t >= a) & (t <= b)
    applied = float(np.max(np.linalg.norm(run["ext_wrench_B"][sel, :3], axis=1))) if sel.any() else 0.0
    c = run["ctrl"]
    tc = c["t_s"]
    selc = (tc >= a) & (tc <= b)
    F_hat = c["wrench_e_hat_B"][:, :3]
    # the raw estimate carries the mocap velocity noise times K_e m (~0.15 N rms after the twist
    # filter); a centred 0.5 s moving average (the estimator's own bandwidth is 1.2 rad/s, so it
    # barely changes the tracked force) shows the force it tracks
    k = max(1, int(round(SMOOTH_S / np.median(np.diff(tc))))) if tc.size > 1 else 1
    F_s = np.column_stack([np.convolve(F_hat[:, i], np.ones(k) / k, mode="same") for i in range(3)])
    est = float(np.max(np.linalg.norm(F_s[selc], axis=1))) if selc.any() else 0.0
    raw = float(np.max(np.linalg.norm(F_hat[selc], axis=1))) if selc.any() else 0.0
    # estimator bias before the pulls (model error, noise): mean |F_hat| over interval V's length before IV
    pre = (tc >= a - 4.0) & (tc < a)
    bias = float(np.mean(np.linalg.norm(F_s[pre], axis=1))) if pre.any() else 0.0
    return {
        "pull_peak_force_n": round(applied, 3),
        "estimated_peak_force_n": round(est, 3),
        "estimated_force_before_pulls_mean_n": round(bias, 3),
        "estimated_peak_force_raw_n": round(raw, 3),
    }


def _settle_time_s(run: dict, tol_m: float = 0.02) -> float | None:
    """First time after which |e_p| stays within ``tol_m`` until the rotary motion starts (28 s)."""
    t, e = run["t_s"], np.linalg.norm(run["e_p_I_m"], axis=1)
    sel = t <= INTERVALS_S["III"][0]
    t, e = t[sel], e[sel]
    out = np.nonzero(e > tol_m)[0]
    if out.size == 0:
        return 0.0
    if out[-1] + 1 >= t.size:
        return None
    return round(float(t[out[-1] + 1]), 3)


def _fly_variant(job: tuple[str, RobustFlightSchedule, FlightControllerConfig, int, RobotParams, bool],
                 ) -> tuple[str, dict]:
    name, sched, cfg, seed, robot, aerodynamics = job
    print(f"robust-flight: flying {name} ...", file=sys.stderr, flush=True)
    return name, fly(sched, cfg, seed, robot=robot, aerodynamics=aerodynamics)


def run(seed: int = 0, workers: int | None = None, robot: RobotParams = PAPER_ROBOT, aerodynamics: bool = False,
        ) -> dict:
    """The test and its ablations on ``robot`` (same seed, same pulls), in vacuum or, with
    ``aerodynamics``, in calm air (wake, ground effect, vibration; the start settled in it). The test
    flight flies first, alone; the independent ablations then fly in ``workers`` processes (default:
    one per CPU core; ``workers`` <= 1: here, one after the other)."""
    sched = robust_flight_schedule(np.random.default_rng(seed), robot=robot)
    variants = {
        "twin": FlightControllerConfig.for_robot(robot),
        "no_estimator": FlightControllerConfig.for_robot(robot, use_estimator=False),
        "no_coupling_model": FlightControllerConfig.for_robot(robot, use_coupling_model=False),
        "quasi_static_coupling": FlightControllerConfig.for_robot(robot, coupling_dynamic_terms=False),
    }
    jobs = [(name, sched, cfg, seed, robot, bool(aerodynamics)) for name, cfg in variants.items()]
    n_workers = min(len(jobs) - 1, workers if workers is not None else (os.cpu_count() or 1))
    t_wall = time.perf_counter()
    # the test flight first, alone (its real-time factor is the one reported), then the ablations
    # side by side in worker processes
    runs = dict([_fly_variant(jobs[0])])
    if n_workers > 1:
        with ProcessPoolExecutor(n_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            runs.update(pool.map(_fly_variant, jobs[1:]))
    else:
        runs.update(map(_fly_variant, jobs[1:]))
    wall_all = time.perf_counter() - t_wall
    tables = {
        name: table_exp1(r["t_s"], r["e_p_I_m"],
                         r["e_rpy_rad"]) if r["diverged"] is None else None for name, r in runs.items()
    }
    main = runs["twin"]
    return {
        "experiment": "robust-flight",
        "seed": int(seed),
        "aerodynamics": bool(aerodynamics),
        "table": tables["twin"],
        "paper": PAPER_TABLE_EXP1,
        "ablation": {
            name: {"table": tables[name], "diverged": runs[name]["diverged"]}
            for name in ("no_estimator", "no_coupling_model", "quasi_static_coupling")
        },
        "estimator": _estimator_figures(main, INTERVALS_S["IV"]),
        "settle_time_2cm_s": _settle_time_s(main),
        "diverged": main["diverged"],
        "realtime_factor": round(main["sim_s"] / main["wall_s"], 2),  # the test flight alone
        # all flights (test + ablations) of this command: simulated seconds per wall second
        "experiment_realtime_factor": round(sum(r["sim_s"] for r in runs.values()) / wall_all, 2),
        "workers": n_workers if n_workers > 1 else 1,
        # CPU time of this process: the machine is shared, wall time depends on the others' load
        "realtime_factor_cpu": round(main["sim_s"] / max(main["cpu_s"], 1e-9), 2),
        "pulls": [
            {"start_s": round(p.start_s, 3), "duration_s": round(p.duration_s, 3),
             "force_I_n": [round(float(x), 3) for x in p.force_I_n]}
            for p in sched.pulls
        ],
    }


# ----------------------------------------------------------------------------- goal and table
def checks(report: dict) -> dict[str, bool]:
    """The robust flight test's goals (settling, tracking, the estimator's effect and accuracy), each True/False."""
    tab = report["table"]
    if tab is None:
        return {"flew": False}
    paper_V = report["paper"]["V"]["mean"]
    no_est = report["ablation"]["no_estimator"]["table"]
    roll_est = tab["IV"]["max"]["roll_deg"]
    roll_no = no_est["IV"]["max"]["roll_deg"] if no_est is not None else math.inf
    est = report["estimator"]
    st = report["settle_time_2cm_s"]
    return {
        "within_2cm_by_6s": st is not None and st <= 6.0,
        "III_max_position_le_4cm": max(tab["III"]["max"][a] for a in ("x_cm", "y_cm", "z_cm")) <= 4.0,
        "V_mean_position_le_paper": all(tab["V"]["mean"][a] <= paper_V[a] for a in ("x_cm", "y_cm", "z_cm")),
        "IV_roll_25pct_smaller_with_estimator": roll_est <= 0.75 * roll_no,
        "estimated_pull_within_20pct": est["pull_peak_force_n"] > 0
        and abs(est["estimated_peak_force_n"] / est["pull_peak_force_n"] - 1.0) <= 0.20,
    }


def passed(report: dict) -> bool:
    return all(checks(report).values())


def render(report: dict) -> str:
    lines = []
    tab, paper = report["table"], report["paper"]
    if tab is None:
        return f"robust-flight: the twin diverged: {report['diverged']}"
    for stat, sym in (("max", "kappa"), ("mean", "mu"), ("std", "sigma")):
        rows = []
        for iv in INTERVALS_S:
            rows.append((f"{sym} {iv}", "  ".join(f"{paper[iv][stat][a]:6.2f}" for a in AXES),
                         "  ".join(f"{tab[iv][stat][a]:6.2f}" for a in AXES)))
        lines.append(render_rows(f"Table_Exp1 {stat} |e| (x y z cm, roll pitch yaw deg)", rows))
    for name, ab in report["ablation"].items():
        if ab["table"] is None:
            lines.append(f"ablation {name}: diverged ({ab['diverged']})")
        else:
            t = ab["table"]
            lines.append(
                f"ablation {name}: IV max roll {t['IV']['max']['roll_deg']:.2f} deg "
                f"(twin {tab['IV']['max']['roll_deg']:.2f}), "
                f"III max |e| x/y/z {t['III']['max']['x_cm']:.2f}/{t['III']['max']['y_cm']:.2f}/"
                f"{t['III']['max']['z_cm']:.2f} cm"
            )
    e = report["estimator"]
    lines.append(
        f"estimator: pull peak {e['pull_peak_force_n']:.2f} N, estimated peak {e['estimated_peak_force_n']:.2f} N "
        f"(before the pulls {e['estimated_force_before_pulls_mean_n']:.2f} N)"
    )
    lines.append(
        f"settled within 2 cm at {report['settle_time_2cm_s']} s; real-time factor {report['realtime_factor']}x "
        f"(CPU {report.get('realtime_factor_cpu', float('nan'))}x); all {len(report['ablation']) + 1} flights "
        f"{report.get('experiment_realtime_factor', float('nan'))}x on {report.get('workers', 1)} worker(s)"
    )
    lines += [f"  [{'ok' if v else 'FAIL'}] {k}" for k, v in checks(report).items()]
    return "\n".join(lines)


__all__ = ["AXES", "INTERVALS_S", "PAPER_TABLE_EXP1", "RobustFlightSchedule", "RobustFlightScheduleConfig", "checks",
           "fly", "passed", "render", "robust_flight_schedule", "run", "table_exp1"]
