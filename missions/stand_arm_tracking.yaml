# Stand-mounted soft-arm test: the vehicle is fixed to the test stand (no flight), the stiffening
# layer is vented, the soft-arm controller (20 Hz) tracks tip targets in the arm base frame S0,
# then the layer is jammed to hold the last pose. Metrics: tip error per target.
mission: stand_arm_tracking
description: Soft-arm tip tracking on the test stand, then jam.
seed: 0
robot:
  end_effector: gripper
  arm: soft
  layer: jammed
  mount: stand
  start: {position_m: [0.0, 0.0, 1.0], eta_deg: 0}
phases:
  - {type: unjam, settle_s: 0.5}
  - {type: arm_target, name: bend +x, tip_m: [0.02, 0.0, 0.158], tolerance_m: 0.004, hold_s: 1.0, timeout_s: 15}
  - {type: arm_target, name: bend -y, tip_m: [0.0, -0.02, 0.158], tolerance_m: 0.004, hold_s: 1.0, timeout_s: 15}
  - {type: jam, settle_s: 0.5}
  - {type: gripper, action: close}
metrics:
  - kind: arm_tip_error
    intervals:
      - {name: all, start_s: 0.0, end_s: 120.0}
