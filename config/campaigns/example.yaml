# Example fault campaign: 200 short runs of scenario `realistic` (S2 with SKF 6205/6203 race radii
# and ball counts) over healthy, race defects on both races of the four bearings, rub at the
# inner disk and the outer rotor, and misaligned pedestals, at speeds drawn between 6000 and
# 10000 r/min (some ramps), seen through typical instruments.
# Why `realistic` and not S2: S2's default race radii put every bearing's defect frequency on a
# multiple of f_I / 5, where the healthy rig has lines of its own (docs/campaigns/README.md).
#   dualrotor campaign config/campaigns/example.yaml --out campaigns/example
# Format: docs/campaigns/README.md. Values SI (the unit is in each key's name; speeds r/min).
schema: dualrotor_ros/campaign
version: 1
description: healthy / race defects (4 bearings x 2 races) / rub / misalignment, 1.5 s runs, SKF geometry
seed: 2022
settings: {publish_rate: 50, preview_rate: 200, compression: zstd}
defaults: {scenario: realistic, duration_s: 1.5, instruments: typical}
groups:
  - name: healthy
    repeat: 32
    sample:
      inner_rpm: {uniform: [6000, 10000]}
  - name: healthy_ramp
    repeat: 8
    set: {inner_rpm: 7000, ramp_to_inner_rpm: 8500, ramp_rate_rpm_per_s: 1000}
  - name: race
    repeat: 12
    grid:
      fault: [race]
      location: [bearing_1.inner_race, bearing_1.outer_race, bearing_2.inner_race,
                 bearing_2.outer_race, bearing_3.inner_race, bearing_3.outer_race,
                 bearing_4.inner_race, bearing_4.outer_race]
    sample:
      inner_rpm: {uniform: [6000, 10000]}
      depth_m: {loguniform: [2.0e-6, 8.0e-6]}
      width_rad: {uniform: [0.05, 0.3]}          # below 2 pi / 9, the smallest ball spacing
      angle_rad: {uniform: [0.0, 6.283185307179586]}
      onset_s: {choice: [0.0, 0.25, 0.5]}
  - name: race_ramp
    repeat: 2
    grid:
      fault: [race]
      location: [bearing_1.inner_race, bearing_1.outer_race, bearing_2.inner_race,
                 bearing_2.outer_race, bearing_3.inner_race, bearing_3.outer_race,
                 bearing_4.inner_race, bearing_4.outer_race]
    set: {inner_rpm: 7000, ramp_to_inner_rpm: 8500, ramp_rate_rpm_per_s: 1000}
    sample:
      depth_m: {loguniform: [2.0e-6, 8.0e-6]}
      width_rad: {uniform: [0.05, 0.3]}
      angle_rad: {uniform: [0.0, 6.283185307179586]}
  - name: rub
    repeat: 12
    grid:
      fault: [rub]
      location: [rub_inner, rub_outer]
    sample:
      inner_rpm: {uniform: [6000, 10000]}
      rub_clearance_m: {uniform: [4.0e-5, 8.0e-5]}
      rub_stiffness_n_per_m: {loguniform: [1.0e7, 1.0e8]}   # a stator ring, stiffer than the supports
      onset_s: {choice: [0.0, 0.25, 0.5]}
  - name: misalignment
    repeat: 8
    grid:
      fault: [misalignment]
      location: [pedestal_1, pedestal_2, pedestal_4]
    sample:
      inner_rpm: {uniform: [6000, 10000]}
      offset_m: {uniform: [2.0e-5, 1.0e-4]}
      offset_angle_rad: {uniform: [0.0, 6.283185307179586]}
      onset_s: {choice: [0.0, 0.25, 0.5]}
