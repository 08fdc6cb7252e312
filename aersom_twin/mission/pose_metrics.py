"""Vehicle pose and arm tip errors from the recorded rows (``mission.rows``), and the tables the
``pose_error_table`` and ``arm_tip_error`` metrics report. Computed from rows only, so the runner
and ``aersom-twin replay`` of its recording give identical numbers.

``_mat_f`` / ``_rpy_of_rel`` are geometry's ``matrix_from_quat`` / ``rpy_from_matrix`` on plain
floats (they run twice per recorded row); tests/test_mission_geometry.py checks they agree.
Imports numpy, geometry, mission.format, mission.results, mission.robust_flight and mission.row_store only.
"""

from __future__ import annotations

import math

import numpy as np

from aersom_twin.geometry import matrix_from_quat
from aersom_twin.mission import format as F
from aersom_twin.mission.results import (
    ArmTargetResult,
    PoseAxes,
    PoseErrorRow,
    PoseErrorTableResult,
    TipErrorAxes,
    TipErrorRow,
    TipErrorTableResult,
)
from aersom_twin.mission.robust_flight import AXES, table_exp1
from aersom_twin.mission.row_store import ColumnStore

POSE_AXES = AXES  # the columns of Table_Exp1


def row_columns(rows, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """``ColumnStore.columns`` of a run's store, or the same arrays from row dicts (a recording's)."""
    if isinstance(rows, ColumnStore):
        return rows.columns(keys)
    out: dict[str, np.ndarray] = {}
    for k in keys:
        vals = [r[k] for r in rows]
        null = [v is None for v in vals]
        if any(null):
            n = len(next(v for v in vals if v is not None)) if not all(null) else 0
            vals = [(0.0,) * n if v is None else v for v in vals]
            out[f"{k}?"] = np.array(null, bool)
        out[k] = np.array(vals, dtype=float)
    return out


def pose_errors(state_rows, command_rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (N,), e_p_I_m (N, 3), e_rpy_rad (N, 3)): vehicle position error p - p_d in I and the
    attitude error as roll/pitch/yaw of R_d^T R, against the reference in effect at each tick
    (rows paired by time). ``state_rows``/``command_rows``: a run's ``ColumnStore`` or row dicts.
    Array arithmetic in the order of ``_mat_f`` / ``_rpy_of_rel`` (so the same floats; the
    inverse trigonometry through ``math`` as there)."""
    if not len(state_rows) or not len(command_rows):
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    s = row_columns(state_rows, ("t_s", "p_IB", "q_IB"))
    c = row_columns(command_rows, ("t_s", "p_IB_d", "q_IB_d"))
    held = ~c["p_IB_d?"] if "p_IB_d?" in c else np.ones(len(c["t_s"]), bool)
    cmd = {round(t, 9): k for k, (t, h) in enumerate(zip(c["t_s"].tolist(), held.tolist(), strict=True)) if h}
    i_s, i_c = [], []
    for i, t in enumerate(s["t_s"].tolist()):
        k = cmd.get(round(t, 9))
        if k is not None:
            i_s.append(i)
            i_c.append(k)
    if not i_s:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    t = s["t_s"][i_s]
    e_p = s["p_IB"][i_s] - c["p_IB_d"][i_c]
    r, d = _mat_v(s["q_IB"][i_s]), _mat_v(c["q_IB_d"][i_c])

    def m(i: int, j: int) -> np.ndarray:  # (R_d^T R)[i, j] per row
        return d[:, i] * r[:, j] + d[:, 3 + i] * r[:, 3 + j] + d[:, 6 + i] * r[:, 6 + j]

    m20 = m(2, 0).tolist()
    pitch = [math.asin(max(-1.0, min(1.0, -x))) for x in m20]
    regular = [abs(x) < 1.0 - 1e-12 for x in m20]
    roll = [math.atan2(a, b) if ok else 0.0 for a, b, ok in zip(m(2, 1).tolist(), m(2, 2).tolist(), regular,
                                                               strict=True)]
    # gimbal lock: all of the remaining rotation into yaw
    yaw = [math.atan2(a, b) if ok else math.atan2(-g, h) for a, b, g, h, ok in zip(
        m(1, 0).tolist(), m(0, 0).tolist(), m(0, 1).tolist(), m(1, 1).tolist(), regular, strict=True)]
    return t, e_p, np.array([roll, pitch, yaw]).T.copy()


def _mat_v(q: np.ndarray) -> np.ndarray:
    """``_mat_f`` of each row of ``q`` (N, 4) wxyz: (N, 9) row-major matrices."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    n = np.sqrt(w * w + x * x + y * y + z * z)
    bad = ~np.isfinite(n) | (n < 1e-12)
    if bad.any():
        matrix_from_quat(q[int(np.argmax(bad))])  # raises its ValueError
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=1)


def _mat_f(q) -> tuple[float, ...]:
    """geometry.matrix_from_quat on plain floats (row-major 9-tuple)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-12:
        matrix_from_quat(np.asarray(q))  # raises its ValueError
    w, x, y, z = w / n, x / n, y / n, z / n
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )


def _rpy_of_rel(r, d) -> list[float]:
    """geometry.rpy_from_matrix(R_d^T R) on plain floats (r, d row-major 9-tuples of R, R_d)."""
    def m(i: int, j: int) -> float:  # (R_d^T R)[i, j]
        return d[i] * r[j] + d[3 + i] * r[3 + j] + d[6 + i] * r[6 + j]

    m20 = m(2, 0)
    pitch = math.asin(max(-1.0, min(1.0, -m20)))
    if abs(m20) < 1.0 - 1e-12:
        roll = math.atan2(m(2, 1), m(2, 2))
        yaw = math.atan2(m(1, 0), m(0, 0))
    else:  # gimbal lock: put all of the remaining rotation into yaw
        roll = 0.0
        yaw = math.atan2(-m(0, 1), m(1, 1))
    return [roll, pitch, yaw]


def pose_error_table(t: np.ndarray, e_p: np.ndarray, e_rpy: np.ndarray,
                     intervals: tuple[F.Interval, ...]) -> PoseErrorTableResult:
    """Table_Exp1 (``robust_flight.table_exp1``) over the intervals that hold samples; an interval
    the run never reached has only ``samples`` 0."""
    out: PoseErrorTableResult = {}
    for iv in intervals:
        n = int(((t >= iv.start_s - 1e-9) & (t <= iv.end_s + 1e-9)).sum())
        if n == 0:
            out[iv.name] = PoseErrorRow(samples=0)
            continue
        row = table_exp1(t, e_p, e_rpy, {iv.name: (iv.start_s, iv.end_s)})[iv.name]
        out[iv.name] = PoseErrorRow(max=PoseAxes(**row["max"]), mean=PoseAxes(**row["mean"]),
                                    std=PoseAxes(**row["std"]), samples=n)
    return out


def _tip_axes(values: np.ndarray) -> TipErrorAxes:
    e_x, e_y, e_z, e_norm = (float(v) for v in values)
    return TipErrorAxes(e_x_mm=e_x, e_y_mm=e_y, e_z_mm=e_z, e_norm_mm=e_norm)


def tip_error_table(t: np.ndarray, errors: np.ndarray, intervals: tuple[F.Interval, ...]) -> TipErrorTableResult:
    """Per interval, over the samples with a <= t <= b: max, mean, std (ddof 0; Table_Exp1's kappa,
    mu, sigma) of the (N, 4) tip errors of ``arm_tip_errors``."""
    out: TipErrorTableResult = {}
    for iv in intervals:
        sel = (t >= iv.start_s - 1e-9) & (t <= iv.end_s + 1e-9)
        e = errors[sel]
        if e.size:
            out[iv.name] = TipErrorRow(interval_s=(iv.start_s, iv.end_s), n=int(sel.sum()),
                                       max=_tip_axes(e.max(axis=0)), mean=_tip_axes(e.mean(axis=0)),
                                       std=_tip_axes(e.std(axis=0)))
        else:
            out[iv.name] = TipErrorRow(interval_s=(iv.start_s, iv.end_s), n=int(sel.sum()))
    return out


def arm_tip_errors(arm_rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(t, (N, 4)): |tip error| per axis in S0 and its norm, mm (measured tip vs target)."""
    rows = [r for r in arm_rows if r["target_S0_m"] is not None]
    if not rows:
        return np.zeros(0), np.zeros((0, 4))
    t = np.array([r["t_s"] for r in rows])
    e = (np.array([r["p_S0S1_measured_m"] for r in rows]) - np.array([r["target_S0_m"] for r in rows])) * 1000.0
    return t, np.hstack([np.abs(e), np.linalg.norm(e, axis=1, keepdims=True)])


def arm_target_phases(mission: F.Mission, events: list[dict], t: np.ndarray,
                      e: np.ndarray) -> tuple[ArmTargetResult, ...]:
    """Per arm_target phase: its duration (start to success) and the tip error norm at its end (mm)."""
    out, start = [], {}
    for ev in events:
        if not isinstance(mission.phases[ev["phase_index"]], F.ArmTarget):
            continue
        if ev["kind"] == "phase_start":
            start[ev["phase_index"]] = ev["t_s"]
        elif ev["kind"] == "phase_end" and ev["phase_index"] in start:
            t0, t1 = start.pop(ev["phase_index"]), ev["t_s"]
            sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
            if not sel.any():
                continue
            out.append(ArmTargetResult(phase_index=ev["phase_index"], phase=ev["phase"], duration_s=t1 - t0,
                                       ok=ev["detail"] == "ok", final_error_mm=float(e[sel][-1, 3])))
    return tuple(out)


__all__ = ["POSE_AXES", "arm_target_phases", "arm_tip_errors", "pose_error_table", "pose_errors", "row_columns",
           "tip_error_table"]
