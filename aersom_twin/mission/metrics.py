"""Mission metrics, computed only from the recorded rows (``mission.rows``), so the runner and
``aersom-twin replay`` of its recording give identical numbers. Imports numpy, geometry and
mission.format only.
"""

from __future__ import annotations

import numpy as np

from aersom_twin.geometry import matrix_from_quat, rpy_from_matrix
from aersom_twin.mission import format as F

POSE_AXES = ("e_x_cm", "e_y_cm", "e_z_cm", "e_roll_deg", "e_pitch_deg", "e_yaw_deg")


def _rpy_deg(q_wxyz: np.ndarray) -> np.ndarray:
    return np.array([np.degrees(rpy_from_matrix(matrix_from_quat(q))) for q in q_wxyz])


def pose_errors(state_rows: list[dict], command_rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,), |errors| (N, 6)): position errors in cm and roll/pitch/yaw errors in deg of the
    vehicle against the reference in effect at each tick (rows paired by time)."""
    cmd = {round(r["t_s"], 9): r for r in command_rows if r["p_IB_d"] is not None}
    t, p, pd, q, qd = [], [], [], [], []
    for s in state_rows:
        c = cmd.get(round(s["t_s"], 9))
        if c is None:
            continue
        t.append(s["t_s"]); p.append(s["p_IB"]); pd.append(c["p_IB_d"]); q.append(s["q_IB"]); qd.append(c["q_IB_d"])
    if not t:
        return np.zeros(0), np.zeros((0, 6))
    e_p = np.abs(np.asarray(p) - np.asarray(pd)) * 100.0
    e_a = _rpy_deg(np.asarray(q)) - _rpy_deg(np.asarray(qd))
    e_a = np.abs((e_a + 180.0) % 360.0 - 180.0)
    return np.asarray(t), np.hstack([e_p, e_a])


def error_table(t: np.ndarray, errors: np.ndarray, intervals, names: tuple[str, ...]) -> dict:
    """{interval: {"interval_s": [a, b], "n": .., "max"|"mean"|"std": {name: value}}} over the samples
    with a <= t <= b (Table_Exp1's kappa, mu, sigma; std with ddof 0)."""
    out = {}
    for iv in intervals:
        sel = (t >= iv.start_s - 1e-9) & (t <= iv.end_s + 1e-9)
        e = errors[sel]
        row: dict = {"interval_s": [iv.start_s, iv.end_s], "n": int(sel.sum())}
        if e.size:
            row["max"] = {k: float(v) for k, v in zip(names, e.max(axis=0))}
            row["mean"] = {k: float(v) for k, v in zip(names, e.mean(axis=0))}
            row["std"] = {k: float(v) for k, v in zip(names, e.std(axis=0))}
        out[iv.name] = row
    return out


def arm_tip_errors(arm_rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(t, (N, 4)): |tip error| per axis in S0 and its norm, mm (measured tip vs target)."""
    rows = [r for r in arm_rows if r["target_S0_m"] is not None]
    if not rows:
        return np.zeros(0), np.zeros((0, 4))
    t = np.array([r["t_s"] for r in rows])
    e = (np.array([r["p_S0S1_measured_m"] for r in rows]) - np.array([r["target_S0_m"] for r in rows])) * 1000.0
    return t, np.hstack([np.abs(e), np.linalg.norm(e, axis=1, keepdims=True)])


def compute_metrics(mission: F.Mission, rows: dict[str, list[dict]]) -> dict:
    """Every metric the mission names, from its rows (``/state``, ``/command``, ``/arm``, ``/events``)."""
    out: dict = {}
    for met in mission.metrics:
        if isinstance(met, F.PoseErrorTable):
            t, e = pose_errors(rows.get("/state", []), rows.get("/command", []))
            out["pose_error_table"] = error_table(t, e, met.intervals, POSE_AXES)
        elif isinstance(met, F.ArmTipError):
            t, e = arm_tip_errors(rows.get("/arm", []))
            out["arm_tip_error"] = error_table(t, e, met.intervals, ("e_x_mm", "e_y_mm", "e_z_mm", "e_norm_mm"))
    phases = [r for r in rows.get("/events", []) if r["kind"] == "phase_end"]
    out["phases_completed"] = sum(1 for r in phases if r["detail"] == "ok")
    return out


__all__ = ["POSE_AXES", "arm_tip_errors", "compute_metrics", "error_table", "pose_errors"]
