# Named scenario overlays on model.yaml (docs/model.md §7 and its "paper_fit overlay" section).
# Each overlay sets dotted keys of the parameter set; `support_beta` is shorthand for the three
# pedestal cubic stiffnesses via beta = alpha e^2 / (k + alpha e^2), e = 50 um (docs/model.md §4).
# Every scenario starts from its own static equilibrium (docs/model.md §5).

scenarios:
  S0:
    description: static equilibrium at rest, no unbalance
    set: {drive.inner_speed: 0.0, drive.outer_speed: 0.0,
          rotor_inner.eccentricity: 0.0, rotor_outer.eccentricity: 0.0}
  S1:
    description: low-speed varying-compliance vibration, 100/120 r/min [P]
    set: {drive.inner_speed: 10.471975511965976, drive.outer_speed: 12.566370614359172}
  S2:
    description: high-speed unbalance response, 10000/12000 r/min [P]; clearances 1 um
    set: {}
  paper_fit:
    description: >-
      paper_fit overlay A620 on S2: phi_II = pi, support beta 0.06, c = 620 N s/m, chosen by a
      search for the paper's clearance routes (docs/model.md, "paper_fit overlay"); verdicts
      per claim in docs/results/REPORT.md.
    set: {rotor_outer.eccentric_angle: 3.141592653589793, support_beta: 0.06,
          pedestal_1.damping: 620.0, pedestal_2.damping: 620.0, pedestal_4.damping: 620.0}
  # Realistic bearing geometry on S2. The default race radii (cage factors 0.4, 0.4, 0.4/0.6,
  # 0.45) make every varying-compliance and ball-pass frequency a multiple of 1/T_eq, so the
  # paper's "quasi-periodic from irreducible VC frequencies" cannot appear. Here the race radii
  # and ball counts are those of SKF deep-groove ball bearings as tabulated by the Case Western
  # Reserve University Bearing Data Center (public test-rig data sheet):
  #   bearings 1, 2, 3: SKF 6205-2RS JEM, 9 balls, ball diameter 7.94 mm (0.3126 in),
  #     pitch diameter 39.04 mm (1.537 in): r_i = (39.04 - 7.94)/2 = 15.55 mm,
  #     r_o = (39.04 + 7.94)/2 = 23.49 mm, cage factor r_i/(r_i + r_o) = 0.39828 (the data
  #     sheet's FTF 0.3983);
  #   bearing 4: SKF 6203-2RS JEM, 8 balls, ball diameter 6.75 mm (0.2656 in), pitch diameter
  #     28.50 mm (1.122 in): r_i = 10.875 mm, r_o = 17.625 mm, cage factor 0.38158.
  # Only the cage kinematics and ball counts change (the force law uses r_i/(r_i + r_o) and
  # N_b); C_b, clearances and everything else stay at the default, so the effect seen is the
  # frequency content alone. At 10000/12000 r/min: VC of bearings 1/2 = 597.4 Hz (17.92 f_eq),
  # bearing 3 = 1680.5 Hz (50.42 f_eq), bearing 4 = 610.6 Hz (18.32 f_eq), f_eq = 33.33 Hz:
  # none a multiple of 1/T_eq. The 6205/6203 bores (25/17 mm) are smaller than the default
  # shafts; the kinematic ratios, not the sizes, enter the model.
  realistic:
    description: >-
      S2 with SKF 6205 (bearings 1-3) and 6203 (bearing 4) race radii and ball counts: VC and
      ball-pass frequencies incommensurate with the shaft speeds
    set: {bearing_1.n_balls: 9, bearing_1.inner_race_radius: 0.01555,
          bearing_1.outer_race_radius: 0.02349, bearing_2.n_balls: 9,
          bearing_2.inner_race_radius: 0.01555, bearing_2.outer_race_radius: 0.02349,
          bearing_3.n_balls: 9, bearing_3.inner_race_radius: 0.01555,
          bearing_3.outer_race_radius: 0.02349, bearing_4.n_balls: 8,
          bearing_4.inner_race_radius: 0.010875, bearing_4.outer_race_radius: 0.017625}
  # The one overlay on the realistic geometry found by `dualrotor identify` for the paper's
  # clearance routes of bearings 1-4 together (docs/identification.md).
  identified:
    description: >-
      realistic geometry with the overlay found by `dualrotor identify` (candidate l50e612c2):
      c = 530.58 N s/m, support beta 0.034045, phi_II = 6.01286 rad, e = 25 um, C_b x 0.5
    set: {bearing_1.n_balls: 9, bearing_1.inner_race_radius: 0.01555,
          bearing_1.outer_race_radius: 0.02349, bearing_2.n_balls: 9,
          bearing_2.inner_race_radius: 0.01555, bearing_2.outer_race_radius: 0.02349,
          bearing_3.n_balls: 9, bearing_3.inner_race_radius: 0.01555,
          bearing_3.outer_race_radius: 0.02349, bearing_4.n_balls: 8,
          bearing_4.inner_race_radius: 0.010875, bearing_4.outer_race_radius: 0.017625,
          pedestal_1.damping: 530.58, pedestal_2.damping: 530.58, pedestal_4.damping: 530.58,
          support_beta: 0.034045, rotor_outer.eccentric_angle: 6.01286,
          rotor_inner.eccentricity: 2.5e-05, rotor_outer.eccentricity: 2.5e-05,
          bearing_1.contact_stiffness: 5.3e+09, bearing_2.contact_stiffness: 5.3e+09,
          bearing_3.contact_stiffness: 5.3e+09, bearing_4.contact_stiffness: 5.3e+09}
  # S2 as a monitoring system sees it: typical figures of API 670-style eddy-current probe
  # systems and industrial piezo accelerometers, with their sources in docs/instruments.md.
  S2-instruments:
    description: S2 seen through API 670-style probes and industrial accelerometers
    set: {sensors.probe_range: 2.0e-3, sensors.probe_runout: 6.0e-6, sensors.probe_noise: 1.0e-7,
          sensors.probe_quantisation: 3.9e-8, sensors.accelerometer_noise: 5.0e-3,
          sensors.keyphasor_jitter: 1.0e-6, sensors.seed: 1}
  S3-I:
    description: inner-excited resonance (outer unbalance removed), speed ratio 1.2
    set: {rotor_outer.eccentricity: 0.0, drive.speed_ratio: 1.2}
  S3-O:
    description: outer-excited resonance (inner unbalance removed), speed ratio 1.2
    set: {rotor_inner.eccentricity: 0.0, drive.speed_ratio: 1.2}

# Sweeps used by `dualrotor sweep` and `dualrotor reproduce` (docs/model.md §7). The S2 grids
# here are the coarse ones of the reconstruction's reference results; `dualrotor reproduce`
# refines them (>= 100 values per bearing, 0.1 um steps at the paper's thresholds).
# Optional `fine: {step, windows: [[lo, hi], ...]}` adds a finer step inside windows.
sweeps:
  S2-b1: {scenario: S2, parameter: bearing_1.clearance, start: 0.0, stop: 10.0e-6, step: 0.5e-6}
  S2-b2: {scenario: S2, parameter: bearing_2.clearance, start: 0.0, stop: 30.0e-6, step: 1.0e-6}
  S2-b3: {scenario: S2, parameter: bearing_3.clearance, start: 0.0, stop: 10.0e-6, step: 0.5e-6}
  S2-b4: {scenario: S2, parameter: bearing_4.clearance, start: 0.0, stop: 10.0e-6, step: 0.5e-6}
  S3-I:
    scenario: S3-I
    parameter: drive.inner_speed
    start: 209.43951023931953    # 2000 r/min
    stop: 1256.6370614359173     # 12000 r/min
    step: 10.471975511965976     # 100 r/min
    support_beta: [0.0, 0.02, 0.05, 0.1]
  S3-O:
    scenario: S3-O
    parameter: drive.outer_speed
    start: 251.32741228718345    # 2400 r/min
    stop: 1507.9644737231006     # 14400 r/min
    step: 12.566370614359172     # 120 r/min
    support_beta: [0.0, 0.02, 0.05, 0.1]
  # 2-D map: motion class over bearing 3 clearance x inner-rotor speed, outer at 1.2x.
  map-b3:
    scenario: paper_fit
    parameter: bearing_3.clearance
    start: 0.3e-6
    stop: 9.0e-6
    step: 0.3e-6
    inner_speed: {start: 628.3185307179587, stop: 1256.6370614359173,    # 6000-12000 r/min
                  step: 25.132741228718345}                               # 240 r/min
    speed_ratio: 1.2
  # The map of the identified set: 60 clearances x 60 inner speeds (6100-12000 r/min in
  # 100 r/min steps, 10000 r/min among them), outer at 1.2x.
  map-identified:
    scenario: identified
    parameter: bearing_3.clearance
    start: 0.1e-6
    stop: 6.0e-6
    step: 0.1e-6
    inner_speed: {start: 638.7905062299245, stop: 1256.6370614359173,    # 6100-12000 r/min
                  step: 10.471975511965976}                               # 100 r/min
    speed_ratio: 1.2
