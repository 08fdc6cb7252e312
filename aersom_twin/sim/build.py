"""``build_twin``: the one way to get a twin of a robot, reset and, for flight, already hovering."""

from __future__ import annotations

from dataclasses import replace

from aersom_twin.interfaces import ArmLoop, FlightLoop
from aersom_twin.params import RobotParams
from aersom_twin.sim.config import TwinConfig
from aersom_twin.sim.twin import Twin


def build_twin(
    config: TwinConfig | None = None,
    *,
    robot: RobotParams | None = None,
    seed: int = 0,
    hover: bool = True,
    jammed: bool = True,
    flight: FlightLoop | None = None,
    arm: ArmLoop | None = None,
) -> Twin:
    """A twin of ``robot`` (default: ``config.robot``) reset with ``seed`` at the configured start
    pose, its rotors already at the speeds that hold the robot there (``hover``; else at rest, as
    for a twin on the test stand; in air, with ``Twin.settle_in_air``), the layer ``jammed`` or not,
    with these loops attached."""
    config = TwinConfig() if config is None else config
    if robot is not None:
        config = replace(config, robot=robot)
    twin = Twin(config, flight=flight, arm=arm)
    twin.reset(seed, jammed=jammed, rotor_speed_rad_s=twin.hover_rotor_speeds() if hover else None)
    if hover:
        twin.settle_in_air()  # in air with an observing flight loop: start in steady air
    return twin


__all__ = ["build_twin"]
