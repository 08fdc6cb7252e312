"""Bare ``mj_step`` rate of the twin's model, the yardstick of the performance figures
(``aersom-twin bench``), and the cost of the twin's aerodynamics (``aero_overhead_pct``)."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.sim.build import build_twin
from aersom_twin.sim.config import TwinConfig
from aersom_twin.sim.model_config import ModelConfig

TICK_S = 0.005  # the mission runner's tick (mission.runner.TICK_S)


def mj_step_rates(duration_s: float = 2.0, config: ModelConfig | None = None,
                  robot: RobotParams = PAPER_ROBOT) -> tuple[float, float]:
    """Bare ``mj_step`` rate of the full model (gripper, soft arm, floor) as the twin flies:
    hovering open loop on the allocated rotor speeds, gripper open, nothing in contact (and, as
    in the twin's flight, collision detection off: the twin disables it while the floor is out of
    reach, and that flag is still set when MuJoCo is timed alone); (steps per second of wall time,
    steps per second of this process's CPU time, which a busy shared machine disturbs less), both
    over the same 100-step bursts, ``duration_s`` of wall time in all."""
    twin = build_twin(TwinConfig(robot=robot, model=config or ModelConfig(), p_IB0_m=(0.0, 0.0, 50.0)))
    twin.set_command(rotor_speed_cmd_rad_s=twin.omega.copy())  # hold the hover speeds
    twin.step(0.2)  # the plant's controls in place; then MuJoCo alone, in 0.1 s bursts from this
    m, d = twin.model, twin.data  # state (held controls would let the rotary joint drift onto its stop)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    n, wall, cpu = 0, 0.0, 0.0
    while wall < duration_s:
        mujoco.mj_setState(m, d, state, spec)
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(100):
            mujoco.mj_step(m, d)
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
        n += 100
    return n / wall, n / max(cpu, 1e-9)


def mj_step_per_s(duration_s: float = 2.0, config: ModelConfig | None = None, cpu_time: bool = False,
                  robot: RobotParams = PAPER_ROBOT) -> float:
    """``mj_step_rates``' wall-time rate, or with ``cpu_time`` its CPU-time rate."""
    per_wall_s, per_cpu_s = mj_step_rates(duration_s, config, robot)
    return per_cpu_s if cpu_time else per_wall_s


HOVER_WINDOW_S = 0.5  # open loop, a twin drifts off hover (1 m in 5 s) and falls after ~20 s: restarted this often


def aero_overhead_pct(duration_s: float = 2.0, robot: RobotParams = PAPER_ROBOT) -> float:
    """Plant cost with aerodynamics on over off, in percent: two twins of the full model (gripper,
    soft arm) hovering in calm air on held rotor commands (no controllers: the plant alone), stepped
    side by side in the runner's 5 ms ticks, 0.05 s bursts alternating; each twin's fastest burst of
    CPU time counts (a busy shared machine slows bursts, never speeds them up). Each twin restarts at
    hover (same seed, rotors at hover speed) every ``HOVER_WINDOW_S`` of its time, outside the timed
    bursts, so both are timed hovering. ``duration_s``: CPU time spent measuring, both together."""
    twins = []
    for on in (True, False):
        twin = build_twin(TwinConfig(robot=robot, p_IB0_m=(0.0, 0.0, 50.0), aerodynamics=on))
        twins.append((twin, twin.omega.copy()))
    best = [math.inf, math.inf]
    spent, n = 0.0, int(round(0.05 / TICK_S))
    while spent < duration_s:
        for i, (twin, omega) in enumerate(twins):
            if twin.time_s == 0.0 or twin.time_s + n * TICK_S > HOVER_WINDOW_S + 1e-9:
                twin.reset(0, rotor_speed_rad_s=omega)
                twin.set_command(rotor_speed_cmd_rad_s=omega)
            t0 = time.process_time()
            for _ in range(n):
                twin.step(TICK_S, observe=False)
            dt = time.process_time() - t0
            best[i], spent = min(best[i], dt), spent + dt
    return 100.0 * (best[0] / best[1] - 1.0)


__all__ = ["aero_overhead_pct", "mj_step_per_s", "mj_step_rates"]
