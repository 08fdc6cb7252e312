"""The MuJoCo twin: model builder (MjSpec), ``Twin`` (physics stepping, plant models, sensors,
disturbances, controller scheduling) and ``build_twin``, pneumatics plant, stiffening layer,
sensors, contacts, scene and task objects, the soft-arm bench tests.

The only package that imports mujoco. May import params, geometry, vehicle, arm, interfaces.
"""

from aersom_twin.sim.addresses import ModelAddresses
from aersom_twin.sim.build import build_twin
from aersom_twin.sim.config import SimulationError, TwinConfig
from aersom_twin.sim.model import build_model, build_spec
from aersom_twin.sim.model_config import END_EFFECTORS, ModelConfig
from aersom_twin.sim.scene import SceneBox, SceneMesh
from aersom_twin.sim.timing import mj_step_per_s
from aersom_twin.sim.twin import AirSettling, Twin

__all__ = [
    "END_EFFECTORS", "AirSettling", "ModelAddresses", "ModelConfig", "SceneBox", "SceneMesh", "SimulationError", "Twin",
    "TwinConfig",
    "build_model", "build_spec", "build_twin", "mj_step_per_s",
]
