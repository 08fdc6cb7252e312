"""Sim performance: bare mj_step of the full model, and Twin.step (plants, sensors, layer, no
controllers) on the same model, per wall second and per CPU second (the machine is shared).
``.venv/bin/python benchmarks/bench_sim.py`` prints one JSON object."""

from __future__ import annotations

import json
import os
import time

import numpy as np

from aersom_twin.sim import ModelConfig, Twin, TwinConfig
from aersom_twin.sim.timing import mj_step_rates


def twin_step_per_s(duration_s: float = 2.0, clock=time.perf_counter) -> float:
    twin = Twin(TwinConfig(model=ModelConfig()))
    twin.reset(0)
    om = twin.hover_rotor_speeds()
    twin.reset(0, rotor_speed_rad_s=om)
    twin.set_command(rotor_speed_cmd_rad_s=om, chamber_pressure_cmd_kpa=np.array([-20.0, 0.0, -5.0]))
    n, t0 = 0, clock()
    while clock() - t0 < duration_s:
        twin.step(0.1)
        n += 100
    return n / (clock() - t0)


def main() -> None:
    bare, bare_cpu = mj_step_rates(3.0)  # wall and CPU time over the same bursts
    tw = twin_step_per_s(3.0)
    tw_cpu = twin_step_per_s(3.0, clock=time.process_time)
    load1 = os.getloadavg()[0]
    print(json.dumps({"mj_step_per_s": round(bare), "twin_step_per_s": round(tw), "twin_over_bare": round(tw / bare, 3),
                      "mj_step_per_cpu_s": round(bare_cpu), "twin_step_per_cpu_s": round(tw_cpu),
                      "twin_over_bare_cpu": round(tw_cpu / bare_cpu, 3), "load_average_1min": round(load1, 2)}))


if __name__ == "__main__":
    main()
