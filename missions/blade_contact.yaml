# Physical interaction with the wind-turbine blade (paper: Physical Interaction with Wind Turbine
# Blade, fig_Exp4_Snapshot, fig_Exp4). The blade of the perception assets is in the scene; its
# D435i cloud (scene.cloud) was filtered and fitted with a NURBS surface and 20 random contact
# points with normals were drawn (perception.random_contact_targets, seed 0); three of them in
# different orientations (indices 16, 5, 10; tests/test_tasks.py regenerates them) are touched with
# the camera probe perpendicular to the surface (tool axis z_E = -normal: the rotary mechanism
# takes eta = asin(n_z)), with a constant penetration (hold_contact push_m) and the stiffening
# layer jammed throughout. Variant: blade_contact_unjammed.yaml (unjammed during each contact).
mission: blade_contact
description: Three perpendicular camera-probe contacts on the fitted blade surface, jammed throughout.
seed: 0
robot:
  end_effector: camera_probe
  arm: soft
  layer: jammed
  mount: flying
  start: {position_m: [0.20, 0.0, 1.38], eta_deg: 0.5}
scene:
  cloud: ../web_assets/clouds/blade_d435i.ply
  task: {kind: blade, mesh: ../web_assets/blade.stl}
phases:
  - {type: hover, name: settle, duration_s: 1.0}
  - type: approach
    name: approach contact 1
    target: {point_m: [0.9835, 0.0105, 1.2011], normal: [-0.9999, 0.0146, 0.0086]}
    standoff_m: 0.08
    speed_m_s: 0.04
    force_threshold_n: 1.0
    timeout_s: 20
  - {type: hold_contact, name: contact 1, duration_s: 3.0, push_m: 0.02, min_force_n: 0.2}
  - {type: release, name: leave contact 1, retreat_m: 0.10, speed_m_s: 0.1}
  - {type: rotate, name: tool axis to contact 2, eta_deg: 25.1, tolerance_deg: 1.0, timeout_s: 8}
  - type: approach
    name: approach contact 2
    target: {point_m: [1.0098, -0.3964, 1.3159], normal: [-0.9057, 0.0044, 0.424]}
    standoff_m: 0.08
    speed_m_s: 0.04
    force_threshold_n: 1.0
    timeout_s: 20
  - {type: hold_contact, name: contact 2, duration_s: 3.0, push_m: 0.02, min_force_n: 0.2}
  - {type: release, name: leave contact 2, retreat_m: 0.10, speed_m_s: 0.1}
  - {type: rotate, name: tool axis to contact 3, eta_deg: 9.6, tolerance_deg: 1.0, timeout_s: 8}
  - type: approach
    name: approach contact 3
    target: {point_m: [0.9868, 0.0343, 1.2323], normal: [-0.986, 0.0116, 0.1663]}
    standoff_m: 0.08
    speed_m_s: 0.04
    force_threshold_n: 1.0
    timeout_s: 20
  - {type: hold_contact, name: contact 3, duration_s: 3.0, push_m: 0.02, min_force_n: 0.2}
  - {type: release, name: leave contact 3, retreat_m: 0.10, speed_m_s: 0.1}
metrics:
  - kind: blade_contact
    max_normal_error_deg: 5.0
  - kind: pose_error_table
    intervals: [{name: all, start_s: 0.0, end_s: 200.0}]
