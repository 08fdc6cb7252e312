"""The robot's sensors as the twin models them: OptiTrack motion capture (the vehicle's pose and a
marker on the arm tip, noisy, delivered after its latency; the twist by finite differences of the
delivered poses, as a mocap bridge computes it), the ZSE30A chamber pressure sensors (noisy,
clipped to their range, 0.1 kPa display steps) and the rotary joint's encoder (quantised through
the gear).

The compiled plant loop (``_kernels.twin_steps``) takes the periodic samples into the arrays held
here, from standard normals drawn in rows ahead of time; Python moves them on (ring -> latency
queue -> delivered) and draws the next rows when the loop has used them up. The rows hold the same
numbers, in the same order, as drawing one sample at a time would.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

import numpy as np

from aersom_twin.arm import inverse_kinematics
from aersom_twin.geometry import rotation_vector
from aersom_twin.interfaces import VehiclePose, frozen_new
from aersom_twin.params import ManipulatorParams, MotionCaptureParams, SoftArmParams
from aersom_twin.sim import _kernels as _k

ENCODER_TICKS_PER_REV = 4096  # Dynamixel XH540 absolute encoder
MOCAP_RING = 8  # samples the compiled loop may take before Python reads them (it stops then)
NOISE_ROWS = 256  # sensor noise rows drawn at a time (~2 s of mocap samples at 120 Hz)


class MocapReading(NamedTuple):
    """What the motion-capture bridge delivers now: the vehicle's pose and twist and the arm tip
    marker in S0, with the chamber lengths that tip gives through Eq.IKArm (fresh arrays)."""

    pose: VehiclePose
    p_S0S1_m: np.ndarray
    chamber_length_m: np.ndarray


class MotionCapture:
    """OptiTrack over Wi-Fi: samples at ``rate_hz`` (taken by the compiled loop into a small ring),
    each delivered ``latency_s`` after it was taken; position / attitude noise per sample (the
    attitude noise as R Rz Ry Rx of three small angles) and ``tip_noise_m`` on the tip marker."""

    def __init__(self, params: MotionCaptureParams, soft_arm: SoftArmParams, *, tip_noise_m: float,
                 noise: bool) -> None:
        self.params = params
        self.soft_arm = soft_arm
        self.tip_noise_m = float(tip_noise_m)
        self.noise_on = bool(noise)
        # the compiled sampler's state (_kernels.MI_* / MF_*), ring and noise rows
        self.mc_i = np.zeros(_k.MI_SIZE, np.int64)
        self.mc_f = np.zeros(_k.MF_SIZE)
        self.ring_t = np.zeros(MOCAP_RING)
        self.ring_p = np.zeros((MOCAP_RING, 3))
        self.ring_R = np.zeros((MOCAP_RING, 3, 3))
        self.ring_tip = np.zeros((MOCAP_RING, 3))
        self.noise = np.zeros((NOISE_ROWS, 6))
        self.tip_noise = np.zeros((NOISE_ROWS, 3))
        self.tmp = np.zeros((3, 3, 3))
        self._queue: deque = deque()
        self._delivered: list = []
        self._cache = None

    def reset(self, rng_pose: np.random.Generator, rng_tip: np.random.Generator) -> None:
        """No samples yet; noise from these streams (pose: position + attitude; tip marker)."""
        self._rng_pose, self._rng_tip = rng_pose, rng_tip
        p = self.params
        self.mc_i[:] = 0
        self.mc_f[:] = (0.0, 1.0 / p.rate_hz, p.position_noise_m, p.attitude_noise_rad, self.tip_noise_m,
                        float(self.noise_on))
        self._draw_noise()
        self._queue = deque()
        self._delivered = []
        self._cache = None

    def _draw_noise(self) -> None:
        self.noise[:] = self._rng_pose.standard_normal(self.noise.shape)
        self.tip_noise[:] = self._rng_tip.standard_normal(self.tip_noise.shape)
        self.mc_i[_k.MI_NOISE] = 0

    def sample_now(self, t: float, qpos, q_free: int, site_xpos, xpos, xmat, site_tip: int, base: int) -> None:
        """A sample at ``t`` (reset), the next one a period later."""
        self.mc_f[_k.MF_NEXT] = t + self.mc_f[_k.MF_PERIOD]
        _k.mocap_sample(t, qpos, q_free, site_xpos, xpos, xmat, site_tip, base, self.mc_i, self.mc_f, self.ring_t,
                        self.ring_p, self.ring_R, self.ring_tip, self.noise, self.tip_noise, self.tmp)
        self.pull(t)

    def has_new_samples(self) -> bool:
        return self.mc_i[_k.MI_PULLED] < self.mc_i[_k.MI_COUNT]

    def pull(self, t: float) -> None:
        """New samples from the ring into the latency queue; fresh noise rows when used up."""
        mi = self.mc_i
        n_ring = self.ring_t.shape[0]
        while mi[_k.MI_PULLED] < mi[_k.MI_COUNT]:
            i = int(mi[_k.MI_PULLED]) % n_ring
            sample = (float(self.ring_t[i]), self.ring_p[i].copy(), self.ring_R[i].copy(), self.ring_tip[i].copy())
            self._queue.append(sample)
            mi[_k.MI_PULLED] += 1
        if mi[_k.MI_NOISE] >= self.noise.shape[0]:
            self._draw_noise()
        self._release(t)

    def _release(self, t: float) -> None:
        lat = self.params.latency_s
        while self._queue and self._queue[0][0] + lat <= t + 1e-9:
            self._delivered.append(self._queue.popleft())
            if len(self._delivered) > 2:
                self._delivered.pop(0)
        if not self._delivered and self._queue:
            # before the first sample arrives the bridge repeats the first one
            self._delivered.append(self._queue[0])

    def reading(self, t: float) -> MocapReading:
        """The last delivered sample at ``t``, its twist from the one before (draws nothing)."""
        self._release(t)
        avail = self._delivered
        last = avail[-1]
        prev = avail[-2] if len(avail) >= 2 else None
        t1, p1, R1, tip = last
        c = self._cache
        if c is not None and c[0] is last and c[1] is prev:
            # same samples as the last call: the derived twist and chamber lengths are too
            v, omega, lengths = c[2].copy(), c[3].copy(), c[4].copy()
        else:
            if prev is not None and last[0] > prev[0]:
                t0, p0, R0, _ = prev
                h = t1 - t0
                v = (p1 - p0) / h
                omega = rotation_vector(R0.T @ R1) / h  # of the relative rotation, body frame
            else:
                v, omega = np.zeros(3), np.zeros(3)
            try:
                lengths = inverse_kinematics(tip, self.soft_arm)
            except ValueError:
                lengths = np.full(3, self.soft_arm.length_m)
            self._cache = (last, prev, v.copy(), omega.copy(), lengths.copy())
        pose = frozen_new(VehiclePose, p_IB=p1.copy(), R_IB=R1.copy(), v_IB=v, omega_B=omega)
        return MocapReading(pose=pose, p_S0S1_m=tip.copy(), chamber_length_m=lengths)


class PressureSensors:
    """Three ZSE30A gauges on the chambers, read at the valve PWM rate (by the compiled loop; here
    at reset): ``meas`` (3,) kPa holds the last readings."""

    def __init__(self, soft_arm: SoftArmParams, *, noise: bool) -> None:
        self.soft_arm = soft_arm
        self.noise_on = bool(noise)
        self.pr_i = np.zeros(1, np.int64)  # noise rows used
        self.pr_f = np.zeros(_k.PF_SIZE)  # _kernels.PF_*
        self.noise = np.zeros((NOISE_ROWS, 3))
        self.meas = np.zeros(3)

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        arm = self.soft_arm
        self.pr_i[:] = 0
        self.pr_f[:] = (0.0, 1.0 / arm.valve_pwm_hz, arm.pressure_sensor_noise_kpa, *arm.pressure_sensor_range_kpa,
                        float(self.noise_on))
        self._draw_noise()
        self.meas[:] = 0.0

    def _draw_noise(self) -> None:
        self.noise[:] = self._rng.standard_normal(self.noise.shape)
        self.pr_i[0] = 0

    def refill(self) -> None:
        """Fresh noise rows if the compiled loop has used them up (before each run of steps)."""
        if self.pr_i[0] >= self.noise.shape[0]:
            self._draw_noise()

    def sample(self, p_chamber_kpa: np.ndarray) -> None:
        """A reading of the chamber pressures now into ``meas``."""
        self.refill()
        _k.pressure_sample(p_chamber_kpa, self.meas, self.pr_i, self.pr_f, self.noise)


class RotaryEncoder:
    """The servo's absolute encoder seen through the 1:``gear_ratio`` gear: the joint angle in
    steps of one encoder tick over the gear ratio."""

    def __init__(self, manipulator: ManipulatorParams) -> None:
        self.resolution_rad = 2 * math.pi / ENCODER_TICKS_PER_REV / manipulator.gear_ratio

    def read(self, eta_rad: float) -> float:
        res = self.resolution_rad
        return round(eta_rad / res) * res


__all__ = ["ENCODER_TICKS_PER_REV", "MocapReading", "MotionCapture", "PressureSensors", "RotaryEncoder"]
