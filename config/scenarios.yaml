# Named scenario overlays on model.yaml (MODEL-SPEC section 7, PAPER-FIT.md). Each overlay sets
# dotted keys of the parameter set; `support_beta` is shorthand for the three pedestal cubic
# stiffnesses via beta = alpha e^2 / (k + alpha e^2), e = 50 um (spec section 4).
# Every scenario starts from its own static equilibrium (spec section 5).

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
      PAPER-FIT overlay A620 on S2: phi_II = pi, support beta 0.06, c = 620 N s/m. Reproduces
      the paper's direct route to chaos for bearings 3 and 4 (claim d); see PAPER-FIT.md.
    set: {rotor_outer.eccentric_angle: 3.141592653589793, support_beta: 0.06,
          pedestal_1.damping: 620.0, pedestal_2.damping: 620.0, pedestal_4.damping: 620.0}
  S3-I:
    description: inner-excited resonance (outer unbalance removed), speed ratio 1.2
    set: {rotor_outer.eccentricity: 0.0, drive.speed_ratio: 1.2}
  S3-O:
    description: outer-excited resonance (inner unbalance removed), speed ratio 1.2
    set: {rotor_inner.eccentricity: 0.0, drive.speed_ratio: 1.2}

# Sweeps used by `dualrotor sweep` and `dualrotor reproduce` (spec section 7).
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
