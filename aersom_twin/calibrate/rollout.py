"""Re-flying a recording's mission with candidate parameters (``fly``, ``fly_job`` for a worker
process) and the residuals calibration minimises: recorded minus re-flown vehicle pose
(``pose_residual``) and summary numbers of the pose error (``statistic``).

Imports numpy, params, mission (runner, pose_metrics), recording.poses and calibrate.spec.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aersom_twin.calibrate.spec import DataItem, StatTarget, loaded_mission, robot_with
from aersom_twin.mission.pose_metrics import pose_errors, row_columns
from aersom_twin.mission.runner import MissionRunner
from aersom_twin.params import RobotParams
from aersom_twin.recording.poses import PoseTrack

_AXIS = {"x": 0, "y": 1, "z": 2, "roll": 0, "pitch": 1, "yaw": 2}


@dataclass(frozen=True)
class Flight:
    """One re-flight: ``t_s`` (N,), ``p_I_m`` (N, 3), ``q_IB`` (N, 4) wxyz; the pose error against the
    reference (``e_t_s`` (M,), ``e_p_m`` (M, 3) in I, ``e_rpy_rad`` (M, 3)); how the run ended."""

    t_s: np.ndarray
    p_I_m: np.ndarray
    q_IB: np.ndarray
    e_t_s: np.ndarray
    e_p_m: np.ndarray
    e_rpy_rad: np.ndarray
    status: str
    reason: str


@dataclass(frozen=True)
class FlyJob:
    """What a worker needs for one rollout (picklable)."""

    item: DataItem
    base: RobotParams
    values: tuple[tuple[str, float], ...]  # (key, value) of every calibrated parameter
    seed: int


def fly(item: DataItem, base: RobotParams, values: dict[str, float], seed: int) -> Flight:
    """Fly ``item``'s mission at ``seed`` on ``base`` with the candidate ``values`` (parameter-file
    keys change the robot, ``mission.`` keys the mission); no recording."""
    robot_values = {k: v for k, v in values.items() if not k.startswith("mission.")}
    mission_values = {k: v for k, v in values.items() if k.startswith("mission.")}
    robot = robot_with(base, robot_values, source="candidate")
    lm = loaded_mission(item, robot, mission_values)
    runner = MissionRunner(lm, seed=seed, robot=robot)
    res = runner.run()
    states, commands = runner.rows["/state"], runner.rows["/command"]
    cols = row_columns(states, ("t_s", "p_IB", "q_IB"))
    t, p, q = cols["t_s"], cols["p_IB"], cols["q_IB"]
    et, ep, ea = pose_errors(states, commands)
    for store in runner.rows.values():
        close = getattr(store, "close", None)
        if close is not None:
            close()
    return Flight(t_s=t, p_I_m=p, q_IB=q, e_t_s=et, e_p_m=ep, e_rpy_rad=ea, status=res.status, reason=res.reason)


def fly_job(job: FlyJob) -> Flight:
    return fly(job.item, job.base, dict(job.values), job.seed)


def _quat_rotvec_err(q_rec: np.ndarray, q_fly: np.ndarray) -> np.ndarray:
    """Rotation vector (N, 3) of R_rec^T R_fly from wxyz quaternions (N, 4) each: the attitude error in B."""
    w1, v1 = q_rec[:, 0], q_rec[:, 1:]
    w2, v2 = q_fly[:, 0], q_fly[:, 1:]
    # conj(q_rec) * q_fly
    w = w1 * w2 + np.sum(v1 * v2, axis=1)
    v = w1[:, None] * v2 - w2[:, None] * v1 - np.cross(v1, v2)
    sign = np.where(w < 0, -1.0, 1.0)
    w, v = w * sign, v * sign[:, None]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, w)
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0)
    return v * scale[:, None]


def resample(flight: Flight, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The flight's (p (N, 3), q (N, 4)) at ``t_s`` (linear; held at the ends: a run that ended early
    keeps its last pose)."""
    p = np.column_stack([np.interp(t_s, flight.t_s, flight.p_I_m[:, i]) for i in range(3)])
    q_src = flight.q_IB.copy()
    flips = np.sum(q_src[1:] * q_src[:-1], axis=1) < 0  # one hemisphere, so interpolation is short-way
    q_src[1:][np.cumsum(flips) % 2 == 1] *= -1.0
    q = np.column_stack([np.interp(t_s, flight.t_s, q_src[:, i]) for i in range(4)])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return p, q


def pose_residual(track: PoseTrack, flight: Flight, position_scale_m: float,
                  attitude_scale_rad: float) -> tuple[np.ndarray, float, float]:
    """(r (6 N,), position RMS m, attitude RMS rad): per recorded sample the recorded minus re-flown
    position (I) over ``position_scale_m`` and the attitude error R_rec^T R_fly as a rotation vector
    over ``attitude_scale_rad``."""
    p, q = resample(flight, track.t_s)
    dp = track.p_I_m - p
    da = _quat_rotvec_err(q, track.q_IB)
    r = np.concatenate([(dp / position_scale_m).ravel(), (da / attitude_scale_rad).ravel()])
    return r, float(np.sqrt(np.mean(dp**2))), float(np.sqrt(np.mean(da**2)))


def statistic(target: StatTarget, t_s: np.ndarray, e_p_m: np.ndarray, e_rpy_rad: np.ndarray) -> float:
    """``target``'s number from pose errors (``t_s`` (M,), ``e_p_m`` (M, 3), ``e_rpy_rad`` (M, 3)); NaN
    when the interval holds no sample (a run that ended before it)."""
    e = (e_p_m if target.quantity == "position" else e_rpy_rad)[:, _AXIS[target.axis]]
    sel = e[(t_s >= target.start_s - 1e-9) & (t_s <= target.end_s + 1e-9)]
    if sel.size == 0:
        return math.nan
    if target.stat.endswith("_abs"):
        sel = np.abs(sel)
    if target.stat.startswith("mean"):
        return float(np.mean(sel))
    if target.stat.startswith("std"):
        return float(np.std(sel))  # population std, as Table_Exp1
    return float(np.max(np.abs(sel)))


__all__ = ["Flight", "FlyJob", "fly", "fly_job", "pose_residual", "resample", "statistic"]
