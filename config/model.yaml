# Default parameter set of the dual-rotor model: docs/model.md §6 (SI units throughout).
# Tags: [P] stated by the paper's surviving text, [S] cross-checked against another source,
# [C] chosen for the reconstruction, [D] derived. Units and allowed ranges of every key are in
# dualrotor_ros/model/specs.py (PARAMETER_SPECS), which refuses anything unknown or out of range.
# Scenario overlays (S0, S1, S2, S3-I, S3-O, paper_fit) are in scenarios.yaml.

rotor_inner:                 # rotor I (inner, LP): solid shaft d30 x 0.8 m + disk d250 x 25 mm [C]
  mass: 14.0                 # kg
  diametral_inertia: 0.34    # kg m^2
  polar_inertia: 0.075       # kg m^2
  eccentricity: 50.0e-6      # m   e = 50 um is the paper's beta reference [P]; as eccentricity [C]
  eccentric_angle: 0.0       # rad initial eccentric angle phi_I [C]
rotor_outer:                 # rotor II (outer, HP): hollow shaft R 40/35 mm + small disk [C]
  mass: 6.0
  diametral_inertia: 0.030
  polar_inertia: 0.020
  eccentricity: 50.0e-6
  eccentric_angle: 0.0

layout:                      # signed lever arms, docs/model.md §1 layout [C], m
  l1: 0.50                   # G_I to bearing 1
  l2: 0.30                   # G_I to bearing 2
  l3: 0.10                   # G_I to bearing 3
  l4: 0.15                   # G_II to bearing 4
  l5: 0.15                   # G_II to bearing 3

pedestal_1:                  # bearing housings on cubic elastic supports, F = k r + alpha r^3 [P]
  mass: 2.0                  # kg [C]
  stiffness: 2.5e6           # N/m [C]: puts all rotor criticals in 4600-9600 r/min
  cubic_stiffness: 1.1111111111111111e14  # N/m^3 [C]/[D]: beta = 0.1 at e = 50 um exactly
  damping: 500.0             # N s/m [C]: zeta 0.04-0.09 for the rotor modes
  offset_x: 0.0              # m rest point of the support moved (misalignment) [C] off
  offset_y: 0.0              # m
pedestal_2:
  mass: 2.0
  stiffness: 2.5e6
  cubic_stiffness: 1.1111111111111111e14
  damping: 500.0
  offset_x: 0.0
  offset_y: 0.0
pedestal_4:
  mass: 2.5
  stiffness: 2.5e6
  cubic_stiffness: 1.1111111111111111e14
  damping: 500.0
  offset_x: 0.0
  offset_y: 0.0

bearing_1:                   # support bearing of rotor I, left end [P]
  n_balls: 8                 # [C] even N_b keeps the static equilibrium symmetric
  inner_race_radius: 0.020   # m [C] 10 mm balls, pitch diameter 50 mm
  outer_race_radius: 0.030   # m [C]
  contact_stiffness: 1.06e10 # N/m^1.5 [C]/[S] Hamrock-Brewe Hertz estimate (ball, n = 3/2)
  clearance: 1.0e-6          # m gamma_0 [C]
  contact_exponent: 1.5      # [P] 3/2 for ball bearings (10/9 for roller bearings)
  cage_phase: 0.0            # rad initial cage angle offset [C]
  roller_contact_stiffness: 6.2236e8  # N/m^(10/9), used when contact_exponent = 10/9 [D]:
                             # Palmgren line contact, 10 mm roller length, both races in series
  inner_race_defect_depth: 0.0   # m local defect (spall) on the inner race, 0 = none [C] off
  inner_race_defect_width: 0.05  # rad arc of the defect on the race (<= 2 pi / n_balls)
  inner_race_defect_angle: 0.0   # rad defect centre on its ring at t = 0, from +x
  outer_race_defect_depth: 0.0
  outer_race_defect_width: 0.05
  outer_race_defect_angle: 0.0
bearing_2:                   # support bearing of rotor I, right end [P]
  n_balls: 8
  inner_race_radius: 0.020
  outer_race_radius: 0.030
  contact_stiffness: 1.06e10
  clearance: 1.0e-6
  contact_exponent: 1.5
  cage_phase: 0.0
  roller_contact_stiffness: 6.2236e8
  inner_race_defect_depth: 0.0
  inner_race_defect_width: 0.05
  inner_race_defect_angle: 0.0
  outer_race_defect_depth: 0.0
  outer_race_defect_width: 0.05
  outer_race_defect_angle: 0.0
bearing_3:                   # intershaft bearing: inner ring on rotor I, outer ring in rotor II [P]
  n_balls: 10
  inner_race_radius: 0.020
  outer_race_radius: 0.030
  contact_stiffness: 1.06e10
  clearance: 1.0e-6
  contact_exponent: 1.5
  cage_phase: 0.0
  roller_contact_stiffness: 6.2236e8
  inner_race_defect_depth: 0.0
  inner_race_defect_width: 0.05
  inner_race_defect_angle: 0.0
  outer_race_defect_depth: 0.0
  outer_race_defect_width: 0.05
  outer_race_defect_angle: 0.0
bearing_4:                   # support bearing of rotor II, left end [P]
  n_balls: 10
  inner_race_radius: 0.045   # m [C] pitch diameter 100 mm, seated on the hollow shaft
  outer_race_radius: 0.055
  contact_stiffness: 1.06e10
  clearance: 1.0e-6
  contact_exponent: 1.5
  cage_phase: 0.0
  roller_contact_stiffness: 6.2236e8
  inner_race_defect_depth: 0.0
  inner_race_defect_width: 0.05
  inner_race_defect_angle: 0.0
  outer_race_defect_depth: 0.0
  outer_race_defect_width: 0.05
  outer_race_defect_angle: 0.0

gravity: 9.81                # m/s^2, acts in -y

# Rub-impact contacts (docs/faults.md), all off (stiffness 0) [C]. Normal force
# k (r - clearance) + c dr/dt beyond contact, Coulomb friction opposing the relative surface speed.
rub_inner:                   # stator ring at the inner-rotor disk (G_I plane)
  clearance: 5.0e-4          # m radial, from the undeflected axis
  stiffness: 0.0             # N/m, 0 = off
  friction: 0.1              # Coulomb coefficient, dry steel on steel about 0.1-0.3
  damping: 0.0               # N s/m normal contact damping
  radius: 0.125              # m disk radius (d250 disk): surface speed omega R
rub_outer:                   # stator ring at the outer rotor (G_II plane)
  clearance: 5.0e-4
  stiffness: 0.0
  friction: 0.1
  damping: 0.0
  radius: 0.040              # m outer radius of the hollow shaft
rub_shafts:                  # rotor I against the bore of rotor II at the intershaft station
  clearance: 5.0e-5          # m radial, relative displacement of the two shafts
  stiffness: 0.0
  friction: 0.1
  damping: 0.0
  radius: 0.015              # m surface radius of the inner shaft (d30)

sensors:                     # instrument imperfections, all 0 = perfect instruments
  probe_noise: 0.0           # m rms white noise of the proximity probes
  probe_quantisation: 0.0    # m quantisation step, 0 = none
  probe_runout: 0.0          # m once-per-turn runout pattern
  probe_range: 0.0           # m linear range (saturation), 0 = unlimited
  accelerometer_noise: 0.0   # m/s^2 rms
  keyphasor_jitter: 0.0      # s rms trigger jitter
  seed: 0                    # noise seed (reproducible runs)

drive:                       # initial speeds and the speed controller
  inner_speed: 1047.1975511965977   # rad/s = 10000 r/min [P] (S2)
  outer_speed: 1256.6370614359173   # rad/s = 12000 r/min [P] (S2)
  outer_direction: 1         # +1 rotor II co-rotates with rotor I [P], -1 counter-rotates
  speed_ratio: 0.0           # > 0: the outer rotor follows the inner one at this ratio (paper: 1.2)
  max_acceleration: 50.0     # rad/s^2 (about 480 r/min per s), limit of the setpoint follower
  max_speed: 2000.0          # rad/s (about 19100 r/min): setpoints above it are refused

simulation:
  dt: 5.0e-6                 # s fixed RK4 step (docs/model.md §9: accuracy, not stability,
                             # limits it; a step too coarse for the stiffest contact warns)
  sample_rate: 10000.0       # Hz output sample rate; must divide 1/dt
  divergence_limit: 5.0e-3   # m |displacement| (tilt: at the farthest bearing) that means divergence
