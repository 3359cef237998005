# A spall on bearing 1's inner race that appears at t = 10 s and deepens over three minutes.
# Times are sim time (s) on the rig's clock; values SI. Use with `fault --schedule FILE` on a
# running rig or `dualrotor simulate --faults FILE`. Format: dualrotor_ros/model/faults.py.
schema: dualrotor_ros/fault_schedule
version: 1
description: bearing 1 inner-race spall, 0.1 rad wide, 1 to 10 um deep between 10 s and 190 s
faults:
  - at: 10.0
    note: the spall appears (0.1 rad = 2 mm of the 20 mm inner race), at the top of the ring
    set: {bearing_1.inner_race_defect_width: 0.1, bearing_1.inner_race_defect_angle: 1.5707963267948966,
          bearing_1.inner_race_defect_depth: 1.0e-6}
  - from: 10.0
    to: 190.0
    every: 5.0
    note: it deepens linearly
    ramp: {bearing_1.inner_race_defect_depth: [1.0e-6, 10.0e-6]}
