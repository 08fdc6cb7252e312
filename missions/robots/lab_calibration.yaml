# Calibration of the lab's unknowns (quantities the paper does not give) on the calibration subset of
# `aersom-twin experiment paper`: the 18 Table_Exp1 rows of interval V ([73, 77] s, undisturbed hover:
# max, mean and std of |e| for x y z roll pitch yaw), chosen before any result. Every other row of
# experiment paper (Table_Exp1 I-IV included) is validation: this file must not see them.
#   nice -n 19 aersom-twin calibrate missions/robots/lab_calibration.yaml --workers 2 --out missions/robots/lab.yaml --json
# Targets are the paper's numbers (cm -> m, deg -> rad), each matched within 25 % of itself (a
# relative weight, so large and small entries count alike). Flown in vacuum as the shipped mission and
# `experiment robust-flight` fly: the rotor vibration (vibration.motor_speed_noise_fraction) acts only
# in air, and in air the paper's gains lose the robust-flight test at 32 s, when the arm turns through a
# rotor's wake (docs/architecture.md, "The air and the paper's gains"), so it is not a parameter here.
calibrate: lab_interval_v
parameters:   # the motion-capture figures params.py marks "assumed"; bounds: physically plausible OptiTrack/Wi-Fi
  - {key: mocap.position_noise_m, min: 0.00001, max: 0.02}
  - {key: mocap.attitude_noise_rad, min: 0.00001, max: 0.05}
  - {key: mocap.latency_s, min: 0.002, max: 0.06}
data:
  - {mission: ../robust_flight.yaml, seed: 1}   # no recording: the targets below are the paper's values
targets: statistics
seeds: [1]   # common random numbers; one seed: the shared machine allowed no more (a [1, 2] run was stopped
             # before its first evaluation, at 3 % of a core per rollout)
max_iterations: 5
statistics:
  - {name: V_max_x, quantity: position, axis: x, stat: max, interval_s: [73, 77], value: 0.0184, tolerance: 0.0046}   # 1.84 cm
  - {name: V_max_y, quantity: position, axis: y, stat: max, interval_s: [73, 77], value: 0.022, tolerance: 0.0055}   # 2.2 cm
  - {name: V_max_z, quantity: position, axis: z, stat: max, interval_s: [73, 77], value: 0.0049, tolerance: 0.001225}   # 0.49 cm
  - {name: V_max_roll, quantity: attitude, axis: roll, stat: max, interval_s: [73, 77], value: 0.034383, tolerance: 0.008596}   # 1.97 deg
  - {name: V_max_pitch, quantity: attitude, axis: pitch, stat: max, interval_s: [73, 77], value: 0.0181514, tolerance: 0.004538}   # 1.04 deg
  - {name: V_max_yaw, quantity: attitude, axis: yaw, stat: max, interval_s: [73, 77], value: 0.0294961, tolerance: 0.007374}   # 1.69 deg
  - {name: V_mean_x, quantity: position, axis: x, stat: mean_abs, interval_s: [73, 77], value: 0.0081, tolerance: 0.002025}   # 0.81 cm
  - {name: V_mean_y, quantity: position, axis: y, stat: mean_abs, interval_s: [73, 77], value: 0.0108, tolerance: 0.0027}   # 1.08 cm
  - {name: V_mean_z, quantity: position, axis: z, stat: mean_abs, interval_s: [73, 77], value: 0.0014, tolerance: 0.00035}   # 0.14 cm
  - {name: V_mean_roll, quantity: attitude, axis: roll, stat: mean_abs, interval_s: [73, 77], value: 0.0218166, tolerance: 0.005454}   # 1.25 deg
  - {name: V_mean_pitch, quantity: attitude, axis: pitch, stat: mean_abs, interval_s: [73, 77], value: 0.00890118, tolerance: 0.002225}   # 0.51 deg
  - {name: V_mean_yaw, quantity: attitude, axis: yaw, stat: mean_abs, interval_s: [73, 77], value: 0.015708, tolerance: 0.003927}   # 0.9 deg
  - {name: V_std_x, quantity: position, axis: x, stat: std_abs, interval_s: [73, 77], value: 0.0047, tolerance: 0.001175}   # 0.47 cm
  - {name: V_std_y, quantity: position, axis: y, stat: std_abs, interval_s: [73, 77], value: 0.0057, tolerance: 0.001425}   # 0.57 cm
  - {name: V_std_z, quantity: position, axis: z, stat: std_abs, interval_s: [73, 77], value: 0.0012, tolerance: 0.0003}   # 0.12 cm
  - {name: V_std_roll, quantity: attitude, axis: roll, stat: std_abs, interval_s: [73, 77], value: 0.00610865, tolerance: 0.001527}   # 0.35 deg
  - {name: V_std_pitch, quantity: attitude, axis: pitch, stat: std_abs, interval_s: [73, 77], value: 0.00523599, tolerance: 0.001309}   # 0.3 deg
  - {name: V_std_yaw, quantity: attitude, axis: yaw, stat: std_abs, interval_s: [73, 77], value: 0.00750492, tolerance: 0.001876}   # 0.43 deg
