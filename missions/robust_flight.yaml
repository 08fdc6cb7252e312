# Robust flight test (paper: Robust Flight Test, fig_Exp1, Table_Exp1).
# The timeline is experiments.robust_flight.RobustFlightScheduleConfig's (tests/test_mission_files.py
# checks they agree): hover at (0, 0, 1.5) m from an initial offset; the rotary mechanism moves
# 0 -> -45 -> 45 -> 0 deg at 28, 32.5 and 40.5 s (servo profile 0.48 rad/s); three random wire pulls
# on the landing gear in [50.6, 69] s drawn from the seed by robust_flight_schedule; quiet until 77 s.
mission: robust_flight
description: Hover under rotary-mechanism coupling and random wire pulls; metrics = Table_Exp1.
seed: 0
robot:
  end_effector: gripper
  arm: soft
  layer: jammed
  mount: flying
  start:
    position_m: [0.17, -0.10, 1.52]   # hover point + initial offset (interval II maxima)
disturbances:
  - kind: robust_flight_pulls
phases:
  - {type: hover, name: converge, position_m: [0.0, 0.0, 1.5], duration_s: 28.0}
  - {type: rotate, name: rotate to -45, eta_deg: -45, at_s: 28.0, tolerance_deg: 2.0, timeout_s: 4.5}
  - {type: rotate, name: rotate to +45, eta_deg: 45, at_s: 32.5, tolerance_deg: 2.0, timeout_s: 8.0}
  - {type: rotate, name: rotate to 0, eta_deg: 0, at_s: 40.5, tolerance_deg: 2.0, timeout_s: 6.5}
  - {type: hover, name: pulls and quiet, at_s: 47.0, duration_s: 30.0}
metrics:
  - kind: pose_error_table
    intervals:
      - {name: I, start_s: 0.0, end_s: 77.0}
      - {name: II, start_s: 0.0, end_s: 28.0}
      - {name: III, start_s: 28.0, end_s: 47.0}
      - {name: IV, start_s: 50.6, end_s: 69.0}
      - {name: V, start_s: 73.0, end_s: 77.0}
