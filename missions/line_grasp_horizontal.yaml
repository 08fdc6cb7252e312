# Dynamic transmission-line grasping, second set-up (paper: fig_Exp3_2): the line is gripped
# horizontally, the rotary mechanism at eta = 0 so the soft arm points forward and is bent by
# gravity (unjammed; ~15 deg of droop with the gripper), the gripper's fingers closing across the
# line from the side. Disturbances as the paper's reproducible ones: ten servo pulls through a fixed
# pulley (half a turn and back each, torque-locked servo: mild, horizontal in x) and manual vertical
# pulls to the ruler marks 5 cm (once), 10 cm (four times), 16 cm (nine times), +-1 cm by hand.
# Variant: line_grasp_horizontal_rigid.yaml (purely rigid arm of the same length and mass).
# Metrics: attitude-error distributions (violin data, fig_Exp3_2(a6), (b6)) and the responses.
mission: line_grasp_horizontal
description: Grasp the tensioned line horizontally with the gravity-bent soft arm and hold it under servo and vertical pulls.
seed: 0
robot:
  end_effector: gripper
  arm: soft
  layer: unjammed
  mount: flying
  start: {position_m: [-0.95, 0.0, 1.23], eta_deg: 0}
scene:
  task: {kind: transmission_line, start_m: [0.0, -1.2, 1.0], end_m: [0.0, 1.2, 1.0], tension_n: 80.0}
disturbances:
  - {kind: line_servo_pulls, start_s: 12.0, count: 10, period_s: 2.5, force_n: [8.0, 0.0, 0.0], point_m: [0.0, 0.3, 1.0]}
  - {kind: line_vertical_pulls, start_s: 38.0, period_s: 1.2, point_m: [0.0, 0.3, 1.0]}
phases:
  - {type: gripper, name: open, action: open}
  - {type: hover, name: settle, duration_s: 1.0}
  - type: approach
    name: reach the line from the side
    # the line sags m g L^2 / (8 T) = 0.25 * 9.81 * 2.4^2 / 640 = 2.2 cm at mid-span
    target: {point_m: [0.0, 0.0, 0.978], normal: [-1.0, 0.0, 0.0]}
    standoff_m: 0.08
    speed_m_s: 0.03
    force_threshold_n: 1.0
    timeout_s: 25
  - {type: gripper, name: grasp, action: close}
  - {type: hover, name: hold the line, duration_s: 1.0}
  - {type: hover, name: servo and vertical pulls, at_s: 11.0, duration_s: 45.0, max_position_error_m: 0.5}
metrics:
  - {kind: line_response, name: servo_pulls, events: servo_pulls, window_s: [12.0, 37.0], response_s: 2.4}
  - {kind: line_response, name: vertical_pulls, events: vertical_pulls, window_s: [38.0, 56.0], response_s: 1.1}
  - kind: pose_error_table
    intervals: [{name: all, start_s: 0.0, end_s: 200.0}, {name: held, start_s: 12.0, end_s: 56.0}]
