# Dynamic transmission-line grasping (paper: Dynamic Transmission-Line Grasping, fig_Exp3_Snapshot,
# fig_Exp3, fig_Exp3_2). A tensioned 9 mm line (cable body chain, 2.4 m between two supports, the far
# end over a tensioner pulley) is grasped from above with the gripper (42 mm opening; arm pointing
# down, eta = 90 deg). While it is held: three ~15 N thrust-gauge pushes on the line in x
# (0.3 m from the grasp point), then ten servo pulls through a fixed pulley (horizontal, x), then
# vertical pulls to the ruler marks 5 cm (once), 10 cm (four times) and 16 cm (nine times).
# Variant of line_grasp.yaml: a purely rigid arm of the same length and mass (same gripper distance
# from the vehicle, paper's comparison assumption). Metrics: position deviation peaks and
# convergence times after each disturbance, attitude-error distributions (violin data).
mission: line_grasp_rigid
description: Grasp a swinging tensioned line from above and hold it under pushes and pulls (purely rigid arm).
seed: 0
robot:
  end_effector: gripper
  arm: rigid
  layer: none
  mount: flying
  start: {position_m: [0.0, 0.0, 1.56], eta_deg: 90}
scene:
  task: {kind: transmission_line, start_m: [0.0, -1.2, 0.72], end_m: [0.0, 1.2, 0.72], tension_n: 80.0}
disturbances:
  - {kind: line_pushes, times_s: [12.0, 18.0, 24.0], force_n: [15.0, 0.0, 0.0], point_m: [0.0, 0.3, 0.7]}
  - {kind: line_servo_pulls, start_s: 30.0, count: 10, period_s: 2.5, force_n: [8.0, 0.0, 0.0], point_m: [0.0, 0.3, 0.7]}
  - {kind: line_vertical_pulls, start_s: 56.0, period_s: 1.2, point_m: [0.0, 0.3, 0.7]}
phases:
  - {type: gripper, name: open, action: open}
  - {type: hover, name: settle, duration_s: 1.0}
  - type: approach
    name: descend onto the line
    target: {point_m: [0.0, 0.0, 0.70], normal: [0.0, 0.0, 1.0]}
    standoff_m: 0.08
    speed_m_s: 0.03
    force_threshold_n: 1.0
    timeout_s: 20
  - {type: gripper, name: grasp, action: close}
  - {type: hover, name: hold the line, duration_s: 1.0}
  - {type: hover, name: pushes and pulls, at_s: 10.0, duration_s: 64.0, max_position_error_m: 0.5}
metrics:
  - {kind: line_response, name: pushes, events: pushes, window_s: [11.0, 30.0], response_s: 5.5}
  - {kind: line_response, name: servo_pulls, events: servo_pulls, window_s: [30.0, 55.0], response_s: 2.4}
  - {kind: line_response, name: vertical_pulls, events: vertical_pulls, window_s: [56.0, 74.0], response_s: 1.1}
  - kind: pose_error_table
    intervals: [{name: all, start_s: 0.0, end_s: 200.0}, {name: held, start_s: 11.0, end_s: 74.0}]
