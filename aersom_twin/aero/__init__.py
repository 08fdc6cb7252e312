"""Aerodynamics and wind of the twin: compiled force laws the plant's kernel calls per step, and the
seeded wind field (RotorPy-style, one module per physical subsystem).

* ``aero_step`` (step.py): the one per-step call: thrust factors, induced velocities, wake axes and the
  aerodynamic wrench on the body. Its inputs are arrays and floats only; ``aero_coefficients(robot)``
  builds its coefficient array once.
* Laws it combines, callable alone: rotor.py (``inflow_thrust_factor``, ``rotor_drag_force``,
  ``rolling_moment``), proximity.py (``ground_effect_ratio``, ``ceiling_effect_ratio``), body.py
  (``body_drag_B``, ``cylinder_drag_I``), vibration.py (unbalance, blade pass, motor-speed noise).
* wake.py: ``wake_velocity_I``, the air velocity the rotors induce at a point (soft arm, tool).
* wind_config.py: ``WindConfig`` (scene configuration; calm by default), ``mil_f_8785c_wind`` presets;
  wind.py: ``WindField`` (state, clock, turbulence ring buffer) and the compiled ``wind_at``.

Integration into the plant (what a physics step needs; nothing here touches MuJoCo):

1. Once per run: ``coef = aero_coefficients(robot)``; ``wind = WindField(config, rng)`` (the run's
   generator: same seed, same wind); rotor angles ``initial_rotor_phases(rng)``, speed-noise states
   ``initial_motor_noise(rng, robot)`` and ``motor_noise_coefficients(dt, robot)``.
2. Before each compiled run of steps up to t_end: ``wind.prepare(t_end)`` (<= ``lookahead_s`` ahead) and
   hand ``wind.kernel_arrays()`` (fixed arrays, refilled in place) and normal draws for the noise down.
3. Per physics step, in the kernel: ``motor_noise_step``; omega_eff = omega (1 + noise); ``rotor_frames_I``;
   ``wind_at`` at the 6 hubs and the body (and ``wind_at_points`` along the arm); two ray casts per rotor from
   its hub, along -z_R and +z_R, against the scene only (not the robot's own arm, whose wake blockage is no
   ground effect), miss -> inf; ``aero_step``, which is ``rotor_air_step`` (what follows the airspeed) then
   ``vibration_step`` (what follows the rotor angle: blade pass, unbalance; its ``disc_axes_B``: the discs'
   unbalance axes fixed in B, rotated rather than projected); rotor thrust = c_F omega_eff^2 thrust_factor;
   add ``wrench_I`` at the centre of mass (the twin writes it and the arm's drag as generalized forces,
   qfrc_applied); for arm segments, air = wind + ``wake_velocity_I`` and ``cylinder_drag_I``;
   ``rotor_phase_step``; after the steps the Python side calls ``wind.step`` for the elapsed time (or sets its
   clock by stepping). The twin's plant calls ``rotor_air_step``, the wind and the wake at 200 Hz and holds
   them, the rest every step (sim/aero_plant.py ``AIR_PERIOD_S`` says why).
4. Recording: a ``/wind`` channel per controller tick: t_s, wind at the body (3, I), airspeed of the body
   (3, B), thrust factors (6,), induced velocities (6,), the aero wrench (6, I).
"""

from aersom_twin._lazy import lazy_exports

# submodule -> the names it defines, imported on first use (PEP 562), so that reading a scene's wind
# (wind_config: numpy only) does not load the compiled force laws (numba) or the turbulence (scipy)
_EXPORTS = {
    "body": ("body_drag_B", "cylinder_drag_I"),
    "coefficients": ("C_SIZE", "aero_coefficients", "hover_induced_velocity_m_s"),
    "proximity": ("ceiling_effect_ratio", "ground_effect_ratio"),
    "rotor": ("inflow_thrust_factor", "rolling_moment", "rotor_drag_force"),
    "step": ("aero_step", "rotor_air_step", "rotor_frames_I", "vibration_step"),
    "vibration": ("blade_pass_factor", "disc_reference_axes", "imbalance_force", "initial_motor_noise",
                  "initial_rotor_phases", "motor_noise_coefficients", "motor_noise_step", "rotor_phase_step"),
    "wake": ("wake_speed", "wake_velocity_I"),
    "wind_config": ("CALM", "GustConfig", "TurbulenceConfig", "WindConfig", "mil_f_8785c_wind"),
    "wind": ("WindField", "wind_at", "wind_at_points"),
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = [
    "aero_step",
    "rotor_air_step",
    "vibration_step",
    "aero_coefficients",
    "C_SIZE",
    "rotor_frames_I",
    "hover_induced_velocity_m_s",
    "inflow_thrust_factor",
    "rotor_drag_force",
    "rolling_moment",
    "ground_effect_ratio",
    "ceiling_effect_ratio",
    "body_drag_B",
    "cylinder_drag_I",
    "wake_speed",
    "wake_velocity_I",
    "imbalance_force",
    "disc_reference_axes",
    "blade_pass_factor",
    "rotor_phase_step",
    "motor_noise_step",
    "motor_noise_coefficients",
    "initial_rotor_phases",
    "initial_motor_noise",
    "WindConfig",
    "TurbulenceConfig",
    "GustConfig",
    "CALM",
    "mil_f_8785c_wind",
    "WindField",
    "wind_at",
    "wind_at_points",
]
