# Peg-in-hole and screwing (paper: Peg-in-Hole and Screwing, fig_Exp5_Snapshot, fig_Exp5).
# An M18 x 50 mm bolt in the bolt installer (arm pointing down, eta = 90 deg) is brought over a
# 35.6 mm hole whose upper surface is a funnel inclined 8 deg (play +-8.8 mm), inserted with the
# stiffening layer jammed, the layer is unjammed, and the spindle turns the bolt into the M18 nut at
# the bottom of the bore (collision geometry with its ISO 4032 countersink; the chamfered bolt end
# reaches the thread only by contact with it; thread-engagement model in sim/task_objects.py:
# misalignment resists tightening). The approach target is the hole as perceived: each seed shifts it by a horizontal
# perception error (sigma 4 mm per axis, mission/tasks.py). Variant: peg_in_hole_unjammed.yaml.
mission: peg_in_hole
description: Jammed approach and insertion, unjam, tighten the bolt into the nut.
seed: 0
robot:
  end_effector: bolt_installer
  arm: soft
  layer: jammed
  mount: flying
  start: {position_m: [-0.25, 0.0, 1.60], eta_deg: 90}
scene:
  task: {kind: peg_hole, position_m: [0.0, 0.0, 0.6]}
phases:
  - {type: goto, name: over the hole, position_m: [0.0, 0.0, 1.495], speed_m_s: 0.15, tolerance_m: 0.01}
  - {type: hover, name: settle over the hole, duration_s: 3.0}
  - type: approach
    name: approach and insert (jammed)
    target: {point_m: [0.0, 0.0, 0.6], normal: [0.0, 0.0, 1.0]}
    standoff_m: 0.12
    speed_m_s: 0.03
    force_threshold_n: 2.0
    timeout_s: 25
  - {type: unjam, name: unjam for tightening, settle_s: 0.5}
  # a thread starts only under axial preload (hand-starting a nut): keep the end's reference 1 cm past
  # the nut face (2 cm below the hole edge + 1 cm) while the spindle turns
  - {type: hold_contact, name: preload the bolt on the nut, duration_s: 1.0, push_m: 0.03, min_force_n: 0.0}
  - {type: screw, name: tighten, turns: 6, timeout_s: 12}
  - {type: hover, name: done, duration_s: 1.0}
metrics:
  - kind: peg_in_hole
    min_turns: 4
  - kind: pose_error_table
    intervals: [{name: all, start_s: 0.0, end_s: 120.0}]
