# An unbalance step on the inner rotor at t = 30 s (a blade loss, a shifted balance weight):
# eccentricity 50 um -> 80 um, at 90 degrees from the original heavy spot's angle reference.
# Times are sim time (s) on the rig's clock; values SI. Format: dualrotor_ros/model/faults.py.
schema: dualrotor_ros/fault_schedule
version: 1
description: inner-rotor unbalance step at 30 s
faults:
  - at: 30.0
    set: {rotor_inner.eccentricity: 80.0e-6}
