"""The live twin the dashboard starts with: the robot hovering beside the wind-turbine blade
under the robust flight controller and the soft-arm controller, built through the same public
APIs the CLI uses (``sim.Twin``, ``control.flight``, ``control.arm``, ``sim.scene``)."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from aersom_twin.interfaces import FlightReference

log = logging.getLogger("aersom_twin.dashboard")

# Where the default scene puts the robot: 1.5 m up, beside the blade (the blade sits on +x).
HOVER_P_IB = np.array([0.0, 0.0, 1.5])


def _blade_scene() -> tuple:
    """The blade as a sim scene object, or () when this build has no blade model."""
    try:
        from aersom_twin.sim import scene as sim_scene

        blade = getattr(sim_scene, "default_blade", None)
        return (blade(),) if callable(blade) else ()
    except Exception:
        log.exception("blade scene object unavailable")
        return ()


def _arm_loop() -> Any | None:
    try:
        from aersom_twin.control import arm as arm_control

        make = getattr(arm_control, "ArmController", None)
        return make() if make is not None else None
    except Exception:
        log.exception("soft-arm controller unavailable")
        return None


class LiveSetup:
    """Builds fresh twins for the dashboard (start, reset) and says where the camera looks."""

    def __init__(self, *, default_scene: bool = True) -> None:
        self.default_scene = default_scene
        self.scene_objects = _blade_scene() if default_scene else ()
        self.hover_p_IB = HOVER_P_IB.copy()
        self.camera_position = (-2.2, -2.6, 2.4)
        self.camera_look_at = (0.4, 0.0, 1.4)

    def make_twin(self) -> Any:
        from aersom_twin.control.flight import FlightController
        from aersom_twin.sim import ModelConfig, Twin, TwinConfig

        cfg = TwinConfig(
            model=ModelConfig(end_effector="gripper", arm_type="soft", scene=self.scene_objects),
            p_IB0_m=tuple(float(x) for x in self.hover_p_IB),
        )
        twin = Twin(cfg, flight=FlightController(), arm=_arm_loop())
        twin.reset(0)
        # Start hovering, not dropping: rotors at the hover speeds the controller would settle to.
        hover = getattr(twin, "hover_rotor_speeds", None)
        if callable(hover):
            twin.reset(0, rotor_speed_rad_s=hover())
        return twin

    @staticmethod
    def initial_reference(twin: Any) -> FlightReference:
        """The twin's flight reference now (a callable reference is evaluated at its time)."""
        ref = twin.flight_reference
        if callable(ref):
            ref = ref(float(twin.time_s))
        if ref is None:
            state = twin.state()
            ref = FlightReference(p_IB_d=np.asarray(state.vehicle.p_IB), R_IB_d=np.asarray(state.vehicle.R_IB))
        return ref
