"""The twin's configuration (``TwinConfig``: what to build, where to start, which parameters) and
its error (``SimulationError``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from aersom_twin.aero.wind import CALM, WindConfig
from aersom_twin.params import (
    PAPER_ROBOT,
    MotionCaptureParams,
    PneumaticsParams,
    RobotParams,
)
from aersom_twin.sim.model_config import ModelConfig


class SimulationError(RuntimeError):
    """MuJoCo reported an instability (NaN/Inf or a solver warning)."""


@dataclass(frozen=True, kw_only=True)
class TwinConfig:
    """``robot``: the parameters of the robot (the paper's by default); ``model``: what to build
    (its parameter sections left None are the robot's); ``stiffening_layer``: the arm has the
    jamming sleeve (paper's robot) or not; ``on_stand``: vehicle welded to a test stand at reset;
    ``p_IB0_m`` / ``yaw0_rad`` / ``eta0_rad``: reset pose; ``mocap`` / ``pneumatics``: sensor and
    plant parameters overriding the robot's; ``sensor_noise``: off gives exact (but still delayed)
    sensors; ``flight_rate_hz`` / ``arm_rate_hz``: controller schedule (None: the robot's, for a
    loop without its own ``rate_hz``); ``aerodynamics``: the twin flies in air (rotor inflow, ground
    and ceiling effect, drag of the airframe and the arm, rotor wake on the arm, vibration, motor-speed
    noise: aersom_twin/aero/) in ``wind``, else in vacuum (thrust c_F omega^2, no other air force);
    ``wind_ramp_s`` > 0: the mean wind rises linearly from calm over the first ``wind_ramp_s`` of a run.
    ``resolve()`` fills in what is left None."""

    robot: RobotParams = PAPER_ROBOT
    model: ModelConfig = field(default_factory=ModelConfig)
    stiffening_layer: bool = True
    on_stand: bool = False
    p_IB0_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw0_rad: float = 0.0
    eta0_rad: float = 0.0
    mocap: MotionCaptureParams | None = None
    pneumatics: PneumaticsParams | None = None
    sensor_noise: bool = True
    flight_rate_hz: float | None = None
    arm_rate_hz: float | None = None
    # off by default: with the paper's flight gains (Table_Parameter: attitude 0.3 N m/rad) the twin hovers in
    # calm air (from a settled start), but the wake on an arm that turns, the push on a blade and turbulence tip
    # it over (docs/architecture.md, "The air and the paper's gains"). Turn it on where the controller copes.
    aerodynamics: bool = False
    wind: WindConfig = CALM
    wind_ramp_s: float = 0.0
    tip_noise_m: float = 0.0003  # assumed: OptiTrack marker on the arm tip, same noise as the vehicle

    def __post_init__(self) -> None:
        if any(r is not None and not r > 0 for r in (self.flight_rate_hz, self.arm_rate_hz)):
            raise ValueError("controller rates must be positive")
        if not (self.wind_ramp_s >= 0.0 and math.isfinite(self.wind_ramp_s)):
            raise ValueError("wind_ramp_s must be >= 0")
        if len(self.p_IB0_m) != 3:
            raise ValueError("p_IB0_m must have 3 entries")

    def resolve(self) -> TwinConfig:
        """Everything left None taken from ``robot``, and ``robot`` made to agree with what this
        configuration sets itself: the twin's one set of parameters, ``robot``."""
        r = self.robot
        model = self.model.resolve(r)
        mocap = r.mocap if self.mocap is None else self.mocap
        pneumatics = r.pneumatics if self.pneumatics is None else self.pneumatics
        flight_hz = r.flight_control.rate_hz if self.flight_rate_hz is None else self.flight_rate_hz
        arm_hz = r.arm_control.rate_hz if self.arm_rate_hz is None else self.arm_rate_hz
        robot = replace(
            r, vehicle=model.vehicle, manipulator=model.manipulator, soft_arm=model.soft_arm, sim_arm=model.sim_arm,
            end_effector=model.end_effector_params, sim=replace(r.sim, physics_rate_hz=model.physics_rate_hz),
            mocap=mocap, pneumatics=pneumatics, flight_control=replace(r.flight_control, rate_hz=flight_hz),
            arm_control=replace(r.arm_control, rate_hz=arm_hz),
        )
        return replace(self, robot=robot, model=model, mocap=mocap, pneumatics=pneumatics, flight_rate_hz=flight_hz,
                       arm_rate_hz=arm_hz)


__all__ = ["SimulationError", "TwinConfig"]
