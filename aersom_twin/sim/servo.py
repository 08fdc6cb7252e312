"""Rotary-mechanism servo model (Remark 1): the Dynamixel's nested profile (velocity and
acceleration limits) feeding an inner position PID, torque through the 1:5 gear limited by the
servo's torque-speed line. Pure numpy; all angles joint side (after the gear)."""

from __future__ import annotations

import math

from aersom_twin.params import MANIPULATOR, ManipulatorParams


class ServoModel:
    def __init__(self, params: ManipulatorParams = MANIPULATOR) -> None:
        self.p = params
        self.reset(0.0)

    def reset(self, eta_rad: float) -> None:
        self.q_ref = float(eta_rad)
        self.v_ref = 0.0
        self.integral = 0.0

    def _profile(self, target: float, dt: float) -> None:
        """Trapezoidal profile: accelerate toward the target at most profile_accel, cruise at
        profile_speed, and brake so it stops on the target."""
        if target == self.q_ref and self.v_ref == 0.0:  # resting on the target: what the branch below gives
            self.v_ref = 0.0
            return
        p = self.p
        vmax, amax = p.profile_speed_rad_s, p.profile_accel_rad_s2
        e = target - self.q_ref
        # speed from which braking at amax stops exactly on the target
        v_stop = math.copysign(math.sqrt(2.0 * amax * abs(e)), e)
        v_des = min(max(v_stop, -vmax), vmax)
        dv = min(max(v_des - self.v_ref, -amax * dt), amax * dt)
        self.v_ref += dv
        step = self.v_ref * dt
        if abs(step) >= abs(e) and abs(self.v_ref) <= amax * dt * 2:
            self.q_ref, self.v_ref = target, 0.0
        else:
            self.q_ref += step

    def torque(self, target_rad: float, q: float, qd: float, dt: float) -> float:
        """Servo-side torque (N m, before the gear) for this step."""
        p = self.p
        lim = math.radians(p.angle_limit_deg)
        self._profile(min(max(float(target_rad), -lim), lim), dt)
        e = self.q_ref - q
        self.integral = min(max(self.integral + e * dt, -0.05), 0.05)
        tau_joint = p.servo_kp_Nm_rad * e + p.servo_kd_Nm_s_rad * (self.v_ref - qd) + p.servo_ki_Nm_rad_s * self.integral
        tau_servo = tau_joint / p.gear_ratio
        # DC-motor torque-speed line: available torque falls to zero at the no-load speed
        w_servo = qd * p.gear_ratio
        frac = 1.0 - abs(w_servo) / p.servo_no_load_speed_rad_s
        stall = p.servo_stall_torque_Nm
        if tau_servo * w_servo > 0:  # driving along the motion
            limit = stall * max(frac, 0.0)
        else:  # braking: full stall torque
            limit = stall
        return min(max(tau_servo, -limit), limit)


def gear_friction_Nm(qd_rad_s: float, friction_Nm: float, regularization_rad_s: float) -> float:
    """Joint-side Coulomb friction of the gear train, opposing the joint speed, linear below
    ``regularization_rad_s`` (a stiff viscous band that holds the joint like stiction does)."""
    s = qd_rad_s / regularization_rad_s
    return -friction_Nm * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)


__all__ = ["ServoModel", "gear_friction_Nm"]
