# Smoke test: two seconds of flight (hover, then a small rotation of the rotary mechanism).
mission: hover_smoke
robot: {mount: flying, start: {position_m: [0, 0, 1.5]}}
phases:
  - {type: hover, duration_s: 1.0}
  - {type: rotate, eta_deg: -20, timeout_s: 5}
metrics:
  - kind: pose_error_table
    intervals: [{name: all, start_s: 0, end_s: 100}]
