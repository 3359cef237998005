# Parameters of the recorder in the main job:  recorder --ros-args --params-file config/recorder.yaml
# `/**` matches the node under any name or namespace.
/**:
  ros__parameters:
    # A new MCAP file every 10 min of recording. A file's chunk index stays in memory until the
    # file is finished, so without splits the recorder's memory grows with the recording's
    # length (docs/performance.md); each file also opens on its own in Foxglove or mcap tools.
    split_duration_s: 600.0
