"""The MuJoCo twin: model builder (MjSpec), ``Twin`` (physics stepping, plant models, sensors,
disturbances, controller scheduling), pneumatics plant, stiffening layer, scene objects.

The only package that imports mujoco. May import params, geometry, vehicle, arm, interfaces.
"""

from aersom_twin.sim.model import END_EFFECTORS, ModelConfig, build_model, build_spec
from aersom_twin.sim.scene import SceneBox, SceneMesh
from aersom_twin.sim.twin import SimulationError, Twin, TwinConfig


def mj_step_per_s(duration_s: float = 2.0, config: ModelConfig | None = None, cpu_time: bool = False) -> float:
    """Bare ``mj_step`` rate of the full model (gripper, soft arm, floor, vehicle in the air),
    steps per second of wall time (``cpu_time``: per second of this process's CPU time, which a
    busy shared machine disturbs less)."""
    import time

    import mujoco

    clock = time.process_time if cpu_time else time.perf_counter
    m = build_model(config or ModelConfig())
    d = mujoco.MjData(m)
    d.qpos[2] = 100.0  # in the air for the whole timing (no floor contacts), as the twin flies
    mujoco.mj_forward(m, d)
    n = 0
    t0 = clock()
    while clock() - t0 < duration_s:
        for _ in range(200):
            mujoco.mj_step(m, d)
        n += 200
    return n / (clock() - t0)


__all__ = ["END_EFFECTORS", "ModelConfig", "SceneBox", "SceneMesh", "SimulationError", "Twin", "TwinConfig", "build_model", "build_spec", "mj_step_per_s"]
