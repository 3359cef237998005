"""``dualrotor reproduce``: regenerate the paper's figure set, the data and REPORT.md.

Li & Chen 2015: Figs 4-5 (low-speed VC response), Fig 6 (run-up waterfall), Figs 7-16
(bifurcation against each bearing's clearance, Poincaré maps, orbits), Figs 17-18 (resonance
curves up and down), plus critical speeds, a 2-D class map and intermittency statistics. Three
models (docs/model.md §6-7): the default reconstruction, the ``paper_fit`` overlay and the
``realistic`` bearing geometry (SKF 6205/6203 race radii, config/scenarios.yaml). REPORT.md
gives one verdict per claim of the paper and model, with its evidence and the rule behind it.
Reference tables are CSV files in ``studies/data``; every number in the report's prose comes
from ``settings`` or from this run. ``--quick`` runs coarse grids (CI).

The package: ``settings`` (models, grids, rules), ``data`` (reference tables, series files,
what ``--from-data`` carries), ``runs`` (simulation tasks and sweep specs), ``figures`` (one
function per figure), ``claims`` (one verdict rule per claim), ``report`` (REPORT.md) and
``passes`` (the second sweep pass: unsettled starts and long continuation branches, merged
into the first) and ``pipeline`` (``reproduce`` and the command line).
"""
from ..sweep import read_rows
from .settings import (DPI, FIG_NAMES, FULL, INTERMITTENCY_MODELS, MODELS, NOT_RUN, ORBIT_FIGS,
                       PERIODIC, QUICK, REFERENCE_RUN, RPM, RULES, S2_BEARINGS, S3_MODELS,
                       SCENARIO, SINGLE, UM, VERDICTS)
from .data import (CARRIED_CELL, CARRIED_ROW, Carried, PREVIOUS_ACCOUNT, PROVENANCE,
                   claim_texts, critical_reference, data_commit, data_rows, head_commit,
                   intermittency_path, jump_reference, log_rows, model_overrides,
                   paper_fit_reference, previous_report, read_intermittency, reference_classes,
                   row_commits, s1_expected, section_clearances, write_intermittency)
from .runs import (branch_specs, intermittency_run, intermittency_series, map_spec, map_title,
                   nonrepeat_ratio, pool_map, runup, s1_run, s2_specs, s2_values, s3_specs,
                   section_run, settle_specs, vc_orders)
from .passes import firm_pairs, merge, second_specs, unsettled
from .figures import (bifurcation_figures, branch_attractors, campbell, fig_6, figs_4_5,
                      intermittency_figure)
from .claims import (agreement, by_direction, census, chaos_threshold, claim_a, claim_b, claim_c,
                     claim_d, claim_e17, claim_e18, claim_f, claim_routes, disagreements,
                     first_not, intermittency_onset, intermittency_part, intermittency_result,
                     longest_run, parts_text, static_rows, verdict, verdict_class)
from .resonance import jump_table, resonance_peaks
from .report import write_report
from .pipeline import (main, main_specs, reproduce, sweep_pass)

__all__ = ['CARRIED_CELL', 'CARRIED_ROW', 'Carried', 'DPI', 'PROVENANCE', 'branch_specs',
           'firm_pairs', 'head_commit', 'log_rows', 'main_specs', 'merge', 'row_commits',
           'second_specs', 'settle_specs', 'sweep_pass', 'unsettled', 'FIG_NAMES', 'FULL',
           'INTERMITTENCY_MODELS', 'MODELS', 'NOT_RUN', 'ORBIT_FIGS', 'PERIODIC',
           'PREVIOUS_ACCOUNT', 'QUICK', 'REFERENCE_RUN', 'RPM', 'RULES', 'S2_BEARINGS',
           'S3_MODELS', 'SCENARIO', 'SINGLE', 'UM', 'VERDICTS', 'agreement', 'bifurcation_figures',
           'branch_attractors', 'by_direction', 'campbell', 'census', 'chaos_threshold', 'claim_a',
           'claim_b', 'claim_c', 'claim_d', 'claim_e17', 'claim_e18', 'claim_f', 'claim_routes',
           'claim_texts', 'critical_reference', 'data_commit', 'data_rows', 'disagreements',
           'fig_6', 'figs_4_5', 'first_not', 'intermittency_figure', 'intermittency_onset',
           'intermittency_part', 'intermittency_path', 'intermittency_result', 'intermittency_run',
           'intermittency_series', 'jump_reference', 'jump_table', 'longest_run', 'main',
           'map_spec', 'map_title', 'model_overrides', 'nonrepeat_ratio', 'paper_fit_reference',
           'parts_text', 'pool_map', 'previous_report', 'read_intermittency', 'read_rows',
           'reference_classes', 'reproduce', 'resonance_peaks', 'runup', 's1_expected', 's1_run',
           's2_specs', 's2_values', 's3_specs', 'section_clearances', 'section_run', 'static_rows',
           'vc_orders', 'verdict', 'verdict_class', 'write_intermittency', 'write_report']
