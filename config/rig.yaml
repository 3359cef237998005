# Parameters of the live rig node:  rig --ros-args --params-file config/rig.yaml
# `/**` matches the node under any name or namespace. Write floats with a decimal point (ROS
# parameters are typed). Model parameters use their dotted names (bearing_3.clearance, ...) and
# override the scenario's values; see `dualrotor_ros/model/specs.py` for units and ranges.
/**:
  ros__parameters:
    scenario: S2               # config/scenarios.yaml: S0, S1, S2, S3-I, S3-O, paper_fit
    real_time_factor: 1.0      # sim s per wall s; 0 = as fast as possible
    publish_rate: 50.0         # Hz, displacement blocks per sim second
    preview_rate: 200.0        # Hz, displacement/preview and joint_states
    publish_clock: true        # /clock for use_sim_time nodes
    drive:
      max_acceleration: 50.0   # rad/s^2, how fast the drive follows a setpoint
    simulation:
      sample_rate: 10000.0     # Hz, displacement samples (1/dt must be a whole multiple)
    # Examples of overrides (a clearance can also be changed on the running rig):
    # bearing_3:
    #   clearance: 5.0e-6      # m
    # rotor_inner:
    #   eccentricity: 30.0e-6  # m
