"""The per-tick data rows of a run (the JSON channels of a recording) and their JSON Schemas.

The runner builds these rows once (plain Python floats, lists, bools); the recorder writes them as
they are and replay decodes them back to equal objects (JSON keeps float64 exactly), so metrics
computed from rows in the runner and from a recording agree bit for bit. Imports numpy and
interfaces only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from aersom_twin.interfaces import Command, FlightReference, Sensors, TwinState

STATE_HZ = 200.0  # /state, /command, /estimate: the flight controller's rate
ARM_HZ = 20.0  # /arm: the soft-arm controller's rate
TF_EVERY = 6  # /tf every 6th 5 ms tick: 33.3 Hz drawing rate


_F64 = np.dtype(np.float64)  # builtin dtypes are singletons: an ``is`` test


def _l(a: np.ndarray) -> list[float]:
    if type(a) is np.ndarray and a.dtype is _F64:  # the usual case: no asarray call (~40 per tick)
        return a.tolist()
    return np.asarray(a, dtype=float).tolist()


def _q(R: np.ndarray) -> list[float]:
    """wxyz (w >= 0) of a rotation matrix as a list: geometry.quat_from_matrix's Shepperd method on
    plain floats (this runs five times per 5 ms tick; the numpy version costs ~8x more and differs
    in last bits; tests/test_mission_geometry.py checks they agree)."""
    (a, b, c), (d, e, f), (g, h, i) = _l(R)
    tr = a + e + i
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = [0.25 * s, (h - f) / s, (c - g) / s, (d - b) / s]
    elif a > e and a > i:
        s = math.sqrt(1.0 + a - e - i) * 2.0
        q = [(h - f) / s, 0.25 * s, (b + d) / s, (c + g) / s]
    elif e > i:
        s = math.sqrt(1.0 + e - a - i) * 2.0
        q = [(c - g) / s, (b + d) / s, 0.25 * s, (f + h) / s]
    else:
        s = math.sqrt(1.0 + i - a - e) * 2.0
        q = [(d - b) / s, (c + g) / s, (f + h) / s, 0.25 * s]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        n = -n
    return [q[0] / n, q[1] / n, q[2] / n, q[3] / n]


def state_row(s: TwinState) -> dict[str, Any]:
    """/state: ground truth of the twin (TwinState flattened; quaternions wxyz)."""
    v = s.vehicle
    return {
        "t_s": float(s.t_s),
        "p_IB": _l(v.p_IB), "q_IB": _q(v.R_IB), "v_IB": _l(v.v_IB), "omega_B": _l(v.omega_B),
        "rotor_speed_rad_s": _l(s.rotor_speed_rad_s),
        "eta_rad": float(s.eta_rad), "eta_rate_rad_s": float(s.eta_rate_rad_s),
        "chamber_length_m": _l(s.chamber_length_m), "chamber_pressure_kpa": _l(s.chamber_pressure_kpa),
        "arc": [float(x) for x in s.arc],
        "p_IS1": _l(s.p_IS1), "q_IS1": _q(s.R_IS1),
        "p_IE": _l(s.p_IE), "q_IE": _q(s.R_IE),
        "contact_force_I_n": _l(s.contact_force_I_n), "external_wrench_B": _l(s.external_wrench_B),
        "jammed": bool(s.jammed), "gripper_opening_m": float(s.gripper_opening_m),
        "spindle_angle_rad": float(s.spindle_angle_rad), "on_stand": bool(s.on_stand),
    }


def command_row(t_s: float, phase_index: int, ref: FlightReference | None, cmd: Command,
                arm_target_S0: np.ndarray | None) -> dict[str, Any]:
    """/command: the reference the runner set and the command the actuators received."""
    return {
        "t_s": float(t_s), "phase_index": int(phase_index),
        "p_IB_d": None if ref is None else _l(ref.p_IB_d),
        "q_IB_d": None if ref is None else _q(ref.R_IB_d),
        "v_IB_d": None if ref is None else _l(ref.v_IB_d),
        "rotor_speed_cmd_rad_s": _l(cmd.rotor_speed_cmd_rad_s), "eta_target_rad": float(cmd.eta_target_rad),
        "chamber_pressure_cmd_kpa": _l(cmd.chamber_pressure_cmd_kpa), "jam": bool(cmd.jam),
        "gripper_opening_m": float(cmd.gripper_opening_m), "spindle_speed_rad_s": float(cmd.spindle_speed_rad_s),
        "arm_target_S0_m": None if arm_target_S0 is None else _l(arm_target_S0),
    }


def estimate_row(t_s: float, sensors: Sensors, wrench_hat_B: np.ndarray | None) -> dict[str, Any]:
    """/estimate: what the onboard software sees (mocap pose) and the estimated external wrench."""
    m = sensors.mocap
    return {
        "t_s": float(t_s), "p_IB": _l(m.p_IB), "q_IB": _q(m.R_IB), "v_IB": _l(m.v_IB),
        "wrench_hat_B": None if wrench_hat_B is None else _l(wrench_hat_B),
    }


def arm_row(t_s: float, sensors: Sensors, state: TwinState, target_S0: np.ndarray | None) -> dict[str, Any]:
    """/arm (20 Hz): soft-arm pressures (measured and true), chamber lengths, tip, target."""
    return {
        "t_s": float(t_s),
        "pressure_measured_kpa": _l(sensors.chamber_pressure_kpa), "pressure_true_kpa": _l(state.chamber_pressure_kpa),
        "chamber_length_measured_m": _l(sensors.chamber_length_m), "chamber_length_true_m": _l(state.chamber_length_m),
        "p_S0S1_measured_m": _l(sensors.p_S0S1_m), "target_S0_m": None if target_S0 is None else _l(target_S0),
        "jammed": bool(sensors.jammed),
    }


def wind_row(t_s: float, air) -> dict[str, Any]:
    """/wind (a run in air): the air at the vehicle (``air``: the twin's ``aero.telemetry()``): wind (I),
    airspeed (B), thrust factors, induced velocities, the aerodynamic force and torque on the vehicle
    about its centre of mass (I: everything beyond the vacuum rotor model c_F omega^2, i.e. airframe
    drag, rotor H-forces, rolling moments, unbalance and the rotors' thrust change) and the arm's drag (I)."""
    w = air.wrench_I.tolist()
    return {
        "t_s": float(t_s), "wind_I_m_s": air.wind_I.tolist(), "airspeed_B_m_s": air.airspeed_B.tolist(),
        "thrust_factor": air.thrust_factor.tolist(), "induced_m_s": air.induced_m_s.tolist(),
        "aero_force_I_n": w[:3], "aero_torque_I_nm": w[3:], "arm_force_I_n": air.arm_force_I.tolist(),
    }


def event_row(t_s: float, kind: str, phase_index: int, phase: str, detail: str = "") -> dict[str, Any]:
    """/events: phase_start, phase_end, disturbance, status."""
    return {"t_s": float(t_s), "kind": kind, "phase_index": int(phase_index), "phase": phase, "detail": detail}


# ----------------------------------------------------------------------------- JSON Schemas


def _vec(n: int, nullable: bool = False) -> dict:
    s = {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n}
    return {"anyOf": [s, {"type": "null"}]} if nullable else s


def _obj(title: str, desc: str, props: dict) -> dict:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "description": desc,
            "type": "object", "properties": props, "required": list(props), "additionalProperties": False}


NUM = {"type": "number"}
INT = {"type": "integer"}
BOOL = {"type": "boolean"}
STR = {"type": "string"}

SCHEMAS: dict[str, tuple[str, dict]] = {
    "/state": ("aersom.State", _obj("aersom.State", "Ground truth of the twin at t_s (SI; quaternions wxyz).", {
        "t_s": NUM, "p_IB": _vec(3), "q_IB": _vec(4), "v_IB": _vec(3), "omega_B": _vec(3),
        "rotor_speed_rad_s": _vec(6), "eta_rad": NUM, "eta_rate_rad_s": NUM, "chamber_length_m": _vec(3),
        "chamber_pressure_kpa": _vec(3), "arc": _vec(4), "p_IS1": _vec(3), "q_IS1": _vec(4), "p_IE": _vec(3),
        "q_IE": _vec(4), "contact_force_I_n": _vec(3), "external_wrench_B": _vec(6), "jammed": BOOL,
        "gripper_opening_m": NUM, "spindle_angle_rad": NUM, "on_stand": BOOL})),
    "/command": ("aersom.Command", _obj("aersom.Command", "Flight reference and actuator commands at t_s.", {
        "t_s": NUM, "phase_index": INT, "p_IB_d": _vec(3, True), "q_IB_d": _vec(4, True), "v_IB_d": _vec(3, True),
        "rotor_speed_cmd_rad_s": _vec(6), "eta_target_rad": NUM, "chamber_pressure_cmd_kpa": _vec(3), "jam": BOOL,
        "gripper_opening_m": NUM, "spindle_speed_rad_s": NUM, "arm_target_S0_m": _vec(3, True)})),
    "/estimate": ("aersom.Estimate", _obj("aersom.Estimate", "Mocap pose the controller sees and the estimated "
                                          "external wrench [f_B (N), tau_B (N m)].", {
        "t_s": NUM, "p_IB": _vec(3), "q_IB": _vec(4), "v_IB": _vec(3), "wrench_hat_B": _vec(6, True)})),
    "/arm": ("aersom.Arm", _obj("aersom.Arm", "Soft arm at 20 Hz: chamber pressures (kPa gauge) and lengths (m).", {
        "t_s": NUM, "pressure_measured_kpa": _vec(3), "pressure_true_kpa": _vec(3),
        "chamber_length_measured_m": _vec(3), "chamber_length_true_m": _vec(3), "p_S0S1_measured_m": _vec(3),
        "target_S0_m": _vec(3, True), "jammed": BOOL})),
    "/wind": ("aersom.Wind", _obj("aersom.Wind", "The air at the vehicle at t_s: wind (I), airspeed (B), rotor "
                                  "thrust factors and induced velocities, aerodynamic force / torque on the "
                                  "vehicle beyond c_F omega^2 (I) and drag on the arm (I).", {
        "t_s": NUM, "wind_I_m_s": _vec(3), "airspeed_B_m_s": _vec(3), "thrust_factor": _vec(6), "induced_m_s": _vec(6),
        "aero_force_I_n": _vec(3), "aero_torque_I_nm": _vec(3), "arm_force_I_n": _vec(3)})),
    "/events": ("aersom.Event", _obj("aersom.Event", "Phase starts/ends, disturbances and the final status.", {
        "t_s": NUM, "kind": {"enum": ["phase_start", "phase_end", "disturbance", "status"]}, "phase_index": INT,
        "phase": STR, "detail": STR})),
    "/metrics": ("aersom.Metrics", _obj("aersom.Metrics", "Mission metrics computed from the recorded rows.", {
        "t_s": NUM, "status": STR, "reason": STR, "metrics": {"type": "object"}})),
}

__all__ = ["ARM_HZ", "SCHEMAS", "STATE_HZ", "TF_EVERY", "arm_row", "command_row", "estimate_row", "event_row",
           "state_row", "wind_row"]
