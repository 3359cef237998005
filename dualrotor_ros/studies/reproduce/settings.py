"""Settings of the reproduction: the models, figure names, grids (FULL, QUICK) and the
verdict rules shown in REPORT.md.
"""
from dualrotor_ros.contract.units import RAD_S_PER_RPM, UM_PER_M

UM = UM_PER_M
RPM = RAD_S_PER_RPM
MODELS = ('default', 'paper_fit', 'realistic', 'identified')
SCENARIO = {'default': 'S2', 'paper_fit': 'paper_fit', 'realistic': 'realistic',
            'identified': 'identified'}
S2_BEARINGS = {'default': (1, 2, 3, 4), 'paper_fit': (1, 2, 3, 4), 'realistic': (1, 2),
               'identified': (1, 2, 3, 4)}
S3_MODELS = ('default', 'paper_fit', 'identified')
INTERMITTENCY_MODELS = ('default', 'paper_fit', 'identified')
REFERENCE_RUN = {'default': 'default_fine', 'paper_fit': 'A_c620_fine'}
FIG_NAMES = {1: ('fig07a', 'fig08'), 2: ('fig07b', 'fig09'), 3: ('fig12a', 'fig13'),
             4: ('fig12b', 'fig14')}
ORBIT_FIGS = {2: (10, 11), 3: (15, 16)}
DPI = 100
VERDICTS = ('reproduced', 'partly reproduced', 'not reproduced', 'contradicted', 'untested')
NOT_RUN = 'not run'      # a part whose runs do not exist on this model


# Grids (µm): (start, stop, step, fine step, fine windows). Full: >= 100 values per bearing,
# 0.1 µm at the paper's thresholds (2 µm for bearing 1; 5 and 20 µm for bearing 2; 2-3.5 µm
# for bearings 3/4, i.e. everywhere for the 0-10 µm sweeps).
FULL = {'dt': 1e-5, 'transient_teq': 80, 'points': 50, 'check_transient': True,
        'lyapunov_near': 3.0, 'continuation_teq': 25, 'continuation_points': 40,
        'grids_um': {1: (0, 10, 0.1, None, ()), 2: (0, 30, 0.4, 0.1, ((4, 6), (19, 21))),
                     3: (0, 10, 0.1, None, ()), 4: (0, 10, 0.1, None, ())},
        'betas': (0.0, 0.02, 0.05, 0.1), 's3_step_rpm': 100.0, 'runup_accel': 50.0,
        # Fig 18 (outer-excited): a 200-turn dwell per speed, half the step, and the β range
        # of "the second critical, not the first" resolved in 0.01 steps.
        's3o_step_rpm': 60.0, 's3o_hold_revs': 200,
        's3o_betas': (0.0, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.1),
        'waterfall_hz': 4.0,
        # The map of the identified set: each point as the S2 static starts (two windows, λ),
        # so its points can be firm.
        'map': 'map-identified', 'map_grid': None, 'map_transient_teq': 80, 'map_points': 50,
        'map_check_transient': True, 's1_long_s': 90.0, 'section_teq': 100,
        'intermittency_um': tuple(round(2.0 + 0.1 * i, 1) for i in range(16)),
        # Where a bearing loses periodic motion above that range (identified bearing 4, at
        # 3.85 µm), its series span the 1.5 µm past the onset instead.
        'intermittency_um_by': {('identified', 4): tuple(round(3.6 + 0.1 * i, 1)
                                                         for i in range(19))},
        'intermittency_returns': 2000,
        # Second pass: static starts still settling (base-difference rms of window B's second
        # half below 0.85 of its first) run again with 4x the transient; continuation with
        # lambda after 200 T_eq at each value on the bearings of the unreported
        # branches (default 2-4: near-P1 at 0-1.8 µm down, P~ at 22.8-23.2 µm) and of the
        # paper's 20 µm window (bearing 2 of each model).
        'settle_ratio': 0.85, 'settle_teq': 320,
        'long_branches': {'default': (2, 3, 4), 'paper_fit': (2,), 'realistic': (2,),
                          'identified': (2,)},
        'branch_teq': 200,
        'branch_points': 80}


QUICK = dict(FULL, transient_teq=60, points=50, continuation_teq=25, continuation_points=40,
             grids_um={1: (0, 10, 2.0, None, ()), 2: (0, 30, 5.0, None, ()),
                       3: (0, 10, 2.0, None, ()), 4: (0, 10, 2.0, None, ())},
             betas=(0.02, 0.05), s3_step_rpm=200.0, runup_accel=200.0, waterfall_hz=8.0,
             s3o_step_rpm=240.0, s3o_hold_revs=40, s3o_betas=(0.02, 0.05),
             map_grid=((1.0, 9.0, 2.0), (8000.0, 12000.0, 1000.0)), map_transient_teq=40,
             map_points=50, s1_long_s=30.0, section_teq=60, intermittency_um=(2.0, 3.0),
             intermittency_um_by={},
             intermittency_returns=300, settle_teq=120, long_branches={})


# Verdict rules (fractions of grid points, µm windows), shown in the report. Parts count
# firm points only, by verdict class (``verdict_class``): 'P1' (a single Poincaré point: firm
# P1, or on real bearing geometry a firm forced torus QPf around one point), 'Pn' (firm
# periodic with n > 1 points, reported as such), 'QP', 'C'; anything not firm is 'weak'.
SINGLE = ('P1',)


PERIODIC = ('P1', 'Pn')
RULES = {'periodic_frac': 0.9, 'chaos_frac': 0.7, 'qp_run': 3, 'qp_none_frac': 0.1,
         'threshold_tol_um': 0.5, 'nonrepeat_periodic': 0.02, 'order_growth': 2.0,
         'bend_rpm': 200.0}
