# A fleet of three rigs on one ROS graph:  dualrotor fleet --fleet config/fleet.yaml
# Each rig runs in its own namespace with its own scenario, speeds (r/min) and faults (rig
# parameters, SI); `schedule` runs a fault schedule on that rig's clock. Clock policy: each rig
# publishes its sim clock on NS/clock, nobody publishes /clock (docs/fleet.md).
schema: dualrotor_ros/fleet
version: 1
description: a healthy rig, one with a bearing-1 outer-race spall, one with a rub ring
defaults: {scenario: S2}
rigs:
  - namespace: /rig_1
    inner_rpm: 10000
    outer_rpm: 12000
  - namespace: /rig_2
    inner_rpm: 8000
    outer_rpm: 9600
    faults: {bearing_1.outer_race_defect_depth: 5.0e-6, bearing_1.outer_race_defect_width: 0.1}
  - namespace: /rig_3
    inner_rpm: 9000
    outer_rpm: 10800
    faults: {rub_inner.clearance: 6.0e-5, rub_inner.stiffness: 2.0e6}
