# Default parameter set of the dual-rotor model: MODEL-SPEC.md section 6 (SI units throughout).
# Tags: [P] stated by the paper's surviving text, [S] cross-checked against another source,
# [C] chosen for the reconstruction, [D] derived. Units and allowed ranges of every key are in
# dualrotor_ros/model/parameters.py (PARAMETER_SPECS), which refuses anything unknown or out of range.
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

layout:                      # signed lever arms, MODEL-SPEC section 1 layout [C], m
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
pedestal_2:
  mass: 2.0
  stiffness: 2.5e6
  cubic_stiffness: 1.1111111111111111e14
  damping: 500.0
pedestal_4:
  mass: 2.5
  stiffness: 2.5e6
  cubic_stiffness: 1.1111111111111111e14
  damping: 500.0

bearing_1:                   # support bearing of rotor I, left end [P]
  n_balls: 8                 # [C] even N_b keeps the static equilibrium symmetric
  inner_race_radius: 0.020   # m [C] 10 mm balls, pitch diameter 50 mm
  outer_race_radius: 0.030   # m [C]
  contact_stiffness: 1.06e10 # N/m^n [C]/[S] Hamrock-Brewe Hertz estimate
  clearance: 1.0e-6          # m gamma_0 [C]
  contact_exponent: 1.5      # [P] 3/2 for ball bearings (10/9 for roller bearings)
  cage_phase: 0.0            # rad initial cage angle offset [C]
bearing_2:                   # support bearing of rotor I, right end [P]
  n_balls: 8
  inner_race_radius: 0.020
  outer_race_radius: 0.030
  contact_stiffness: 1.06e10
  clearance: 1.0e-6
  contact_exponent: 1.5
  cage_phase: 0.0
bearing_3:                   # intershaft bearing: inner ring on rotor I, outer ring in rotor II [P]
  n_balls: 10
  inner_race_radius: 0.020
  outer_race_radius: 0.030
  contact_stiffness: 1.06e10
  clearance: 1.0e-6
  contact_exponent: 1.5
  cage_phase: 0.0
bearing_4:                   # support bearing of rotor II, left end [P]
  n_balls: 10
  inner_race_radius: 0.045   # m [C] pitch diameter 100 mm, seated on the hollow shaft
  outer_race_radius: 0.055
  contact_stiffness: 1.06e10
  clearance: 1.0e-6
  contact_exponent: 1.5
  cage_phase: 0.0

gravity: 9.81                # m/s^2, acts in -y

drive:                       # initial speeds and the speed controller
  inner_speed: 1047.1975511965977   # rad/s = 10000 r/min [P] (S2)
  outer_speed: 1256.6370614359173   # rad/s = 12000 r/min [P] (S2)
  speed_ratio: 0.0           # > 0: the outer rotor follows the inner one at this ratio (paper: 1.2)
  max_acceleration: 50.0     # rad/s^2 (about 480 r/min per s), limit of the setpoint follower
  max_speed: 2000.0          # rad/s (about 19100 r/min): setpoints above it are refused

simulation:
  dt: 5.0e-6                 # s fixed RK4 step (spec section 9: accuracy, not stability, limits it)
  sample_rate: 10000.0       # Hz output sample rate; must divide 1/dt
  divergence_limit: 5.0e-3   # m |displacement| (tilt: at the farthest bearing) that means divergence
