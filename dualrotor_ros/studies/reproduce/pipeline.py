"""The reproduction end to end (``reproduce``) and its command line (``main``)."""
from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from dualrotor_ros.contract.units import M_PER_UM, S_PER_MIN

from ..evidence import coexisting
from ..sweep import (SweepSpec, completeness, plot_bifurcation, plot_map, plot_resonance,
                     read_rows, run_sweeps, sweep_paths)
from .claims import (agreement, claim_a, claim_b, claim_c, claim_d, claim_e17, claim_e18, claim_f,
                     claim_routes, disagreements, intermittency_onset, intermittency_part,
                     intermittency_result, static_rows)
from .data import (Carried, PREVIOUS_ACCOUNT, claim_texts, data_commit, head_commit,
                   intermittency_path, log_rows, paper_fit_reference, previous_report, row_commits,
                   section_clearances)
from .figures import (bifurcation_figures, branch_attractors, campbell, fig_6, figs_4_5,
                      intermittency_figure)
from .passes import firm_pairs, merge, second_specs
from .report import write_report
from .resonance import jump_table, resonance_peaks
from .runs import (intermittency_series, map_spec, map_title, pool_map, runup, s1_run, s2_specs,
                   s3_specs, section_run)
from .settings import (FIG_NAMES, FULL, INTERMITTENCY_MODELS, MODELS, ORBIT_FIGS, QUICK,
                       S2_BEARINGS, S3_MODELS, SCENARIO)


def main_specs(settings: Mapping) -> tuple[list[SweepSpec], SweepSpec | None]:
    """The sweeps of a reproduction: S2 per model and bearing, S3 per model, the map."""
    specs = [s for m in MODELS for s in s2_specs(m, settings)]
    specs += [s for m in S3_MODELS for s in s3_specs(m, settings)]
    mspec = map_spec(settings) if settings['map'] else None
    return specs + ([mspec] if mspec else []), mspec


def sweep_pass(specs: Sequence[SweepSpec], data: str | os.PathLike, jobs: int,
               progress: bool = True) -> dict[str, tuple[Path, Path, Path]]:
    """run_sweeps, logging the rows each sweep gained and the commit that computed them
    (data/provenance.csv)."""
    before = {n: len(read_rows(p[0])) for n, p in sweep_paths(specs, data).items()}
    commit = head_commit()
    paths = run_sweeps(specs, data, jobs, progress=progress, draw=False)
    log_rows(data, {n: len(read_rows(p[0])) - before[n] for n, p in paths.items()}, commit)
    return paths


def reproduce(out: str | os.PathLike, quick: bool = False, jobs: int | None = None,
              progress: bool = True, reuse_only: bool = False, from_data: bool = False,
              record_intermittency: bool = False) -> tuple[Path, float]:
    """from_data: no simulation at all; the verdicts of the tables in <out>/data by the
    current rules (the Figs 4-6 cells, the S1 checks and the figures that need runs are
    carried from <out>/REPORT.md). record_intermittency (with from_data): run and store the
    intermittency series first (a few core-minutes)."""
    settings = QUICK if quick else FULL
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = out / 'data'
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    timings = {}
    previous = previous_report(out / 'REPORT.md') if from_data else None
    specs, mspec = main_specs(settings)
    if reuse_only or from_data:     # figures and verdicts from the sweep rows in <out>/data
        paths = sweep_paths(specs, data)
    else:
        paths = sweep_pass(specs, data, jobs, progress)
    # Second pass: the unsettled static starts and the long continuation branches.
    first = {m: {b: paths[f'{m}_S2-b{b}'][:2] for b in S2_BEARINGS[m]} for m in MODELS}
    extra_specs = [s for m in MODELS for s in second_specs(m, settings, first[m])]
    if reuse_only or from_data:
        extra_paths = sweep_paths(extra_specs, data)
    else:
        extra_paths = sweep_pass(extra_specs, data, jobs, progress)
    complete = completeness(specs + extra_specs, data)
    timings['sweeps'] = time.perf_counter() - t0
    t1 = time.perf_counter()
    sec = section_clearances()
    if from_data:
        s1_runs = runups = [None] * len(MODELS)
        sec_out = None
        int_series = intermittency_series(settings, data, jobs, run=record_intermittency)
    else:
        # Long S1 runs, run-ups, Poincaré/orbit sections and intermittency series.
        s1_runs = pool_map(s1_run, [(m, 9.0 + settings['s1_long_s']) for m in MODELS], jobs)
        runups = pool_map(runup, [(m, settings['runup_accel']) for m in MODELS], jobs)
        sec_tasks = [(SCENARIO[m], f'bearing_{b}.clearance', c * M_PER_UM, settings['dt'],
                      settings['transient_teq'], settings['section_teq'])
                     for m in MODELS for b in S2_BEARINGS[m] for c in sec[b]]
        sec_out = iter(pool_map(section_run, sec_tasks, jobs))
        int_series = intermittency_series(settings, data, jobs)
    timings['sections and runs'] = time.perf_counter() - t1
    t2 = time.perf_counter()
    ref = paper_fit_reference()
    texts = claim_texts()
    results = {'claims': {}}
    for mi, model in enumerate(MODELS):
        res = {'campbell': campbell(model, out)}
        claims = {}
        if from_data:
            for cid in ('a', 'f'):
                figs = texts[cid][0]
                claims[cid] = Carried(previous['cells'].get((figs, model), 'not in the report'),
                                      previous['disagreements'].get(f'* **{model}**, {figs}',
                                                                    []))
            res['s1_files'] = [f'fig04_{model}_s1_inner.png', f'fig05_{model}_s1_outer.png',
                               f'fig04_{model}_s1_bearing_spectra.png']
            res['fig6_files'] = [f'fig06_{model}_{n}.png' for n in
                                 ('waterfall_inner', 'waterfall_inner_log', 'waterfall_outer',
                                  'waterfall_outer_log', 'orders')]
            res['s1_measured'] = []
        else:
            s1 = figs_4_5(model, out, s1_runs[mi])
            fig6 = fig_6(model, out, settings, runups[mi])
            res['s1_files'], res['fig6_files'] = s1['files'], fig6['files']
            res['s1_measured'] = s1['measured']
            claims['a'], claims['f'] = claim_a(model, s1), claim_f(fig6)
        bs = S2_BEARINGS[model]
        rows, pts = {}, {}
        for b in bs:
            extra = [(src, read_rows(extra_paths[n][0]), read_rows(extra_paths[n][1]))
                     for src, n in (('settle', f'{model}_S2-b{b}_settle'),
                                    ('branch', f'{model}_S2-b{b}_branch')) if n in extra_paths]
            rows[b], pts[b] = merge(read_rows(paths[f'{model}_S2-b{b}'][0]),
                                    read_rows(paths[f'{model}_S2-b{b}'][1]), extra)
        static = {b: static_rows(rows[b], pts[b], settings['check_transient']) for b in bs}
        res['s2_rows'] = rows
        # Most continuation runs carry no lambda: compare starts by geometry, not by class.
        res['coexist'] = {b: coexisting(branch_attractors(rows[b], pts[b]), by_kind=False)
                          for b in bs}
        res['firm_pairs'] = {b: firm_pairs(rows[b], pts[b], res['coexist'][b]) for b in bs}
        res['agreement'] = {b: agreement(model, b, rows[b], ref) for b in bs}
        if from_data:
            res['bif_files'] = []
            for b in bs:
                bif, pmap = FIG_NAMES[b]
                path = out / f'{bif}_{model}_bifurcation_b{b}.png'
                plot_bifurcation(rows[b], pts[b], path, coexist=sorted(res['coexist'][b]),
                                 title=f'{bif[3:]} ({model}): Poincaré returns every T_eq '
                                       f'against the clearance of bearing {b}, 10000/12000 '
                                       'r/min')
                res['bif_files'] += [path.name, f'{pmap}_{model}_poincare_b{b}.png']
            res['bif_files'] += [f'fig{no}_{model}_orbits_{rot}_b{b}.png'
                                 for b, nos in ORBIT_FIGS.items() if b in bs
                                 for rot, no in zip(('I', 'II'), nos)]
        else:
            sections = {b: [(c, next(sec_out)) for c in sec[b]] for b in bs}
            res['bif_files'] = bifurcation_figures(model, out, rows, pts, res['coexist'],
                                                   sections)
        inter = {}
        res['intermittency_files'] = []
        if model in INTERMITTENCY_MODELS:
            for b in (3, 4):
                series = int_series.get((model, b)) or {}
                if not series:
                    continue
                inter[b] = intermittency_result(series, intermittency_onset(static[b]))
                res['intermittency_files'].append(
                    intermittency_figure(model, b, out, series, inter[b]))
        info = {}
        claims['b'], info[1] = claim_b(static[1])
        claims['c'], info[2] = claim_c(static[2])
        for b in (3, 4):
            if b in bs:
                claims[f'd{b}'], info[b] = claim_d(static[b])
                claims[f'd{b}'].append(intermittency_part(inter.get(b)))
        res['claim_info'] = info
        claims['r'] = claim_routes(model, res)
        res['jumps'], res['s3_files'] = {}, []
        if model in S3_MODELS:
            peaks = {}
            for e, name, no in (('inner', 'S3-I', 17), ('outer', 'S3-O', 18)):
                s3 = read_rows(paths[f'{model}_{name}'][0])
                res['jumps'][e] = jump_table(s3, e)
                # Where the up-sweep peaks (its largest amplitude; the range end when it rides
                # the upper branch all the way).
                peaks[e] = {b: res['jumps'][e][(b, 'up')]['peak_rpm']
                            for b in settings['betas'] if (b, 'up') in res['jumps'][e]}
                peaks[e + '0'] = resonance_peaks(s3, e, min(settings['betas']))
                for log in (False, True):
                    path = out / f'fig{no}_{model}_resonance_{e}{"_log" if log else ""}.png'
                    plot_resonance(s3, path, log=log,
                                   title=f'Fig {no} ({model}): resonance curves, {e}-excited '
                                         '(solid up, dashed down)')
                    res['s3_files'].append(path.name)
            claims['e17'] = claim_e17(res['jumps']['inner'], peaks['inner'])
            claims['e18'], _ = claim_e18(res['jumps']['outer'], peaks['outer0'])
        results['claims'][model] = claims
        results[model] = res
    if mspec:
        rows = read_rows(paths[mspec.name][0])
        path = out / f'{mspec.name}.png'
        kinds = plot_map(rows, path, title=map_title(mspec))[1]
        n_run = sum(r['run_s'] or 0 for r in rows)
        n_firm = sum(r['confidence'] == 'firm' for r in rows)
        two = mspec.check_transient
        results['map'] = {
            'file': path.name, 'csv': Path(paths[mspec.name][0]).name,
            'firm': n_firm, 'points': len(rows),
            'text': (f'{mspec.scenario}, {len(mspec.values)} clearances × {len(mspec.speeds)} '
                     f'inner speeds ({len(rows)} points, each from its own static equilibrium, '
                     f'{mspec.transient_teq} T_eq dropped, {mspec.points} returns'
                     + (f', then window B after {2 * mspec.transient_teq} T_eq, λ per point: '
                        'the classes and firm rules of the S2 sweeps' if two else
                        ', no λ: class from the returns, the contraction test and the 0-1 test')
                     + '). Counts: ' + ', '.join(f'{k} {v}' for k, v in kinds.items() if v)
                     + f'; **firm {n_firm} of {len(rows)} ({n_firm / max(len(rows), 1):.0%})**'
                     + ('' if two else ' (one window and no λ per point), so the map '
                        'illustrates and decides no verdict')
                     + f'. Compute: {n_run / S_PER_MIN:.1f} core-min (the rows\' run times; '
                     f'{n_run / S_PER_MIN / 2:.1f} min on 2 cores).')}
    results['data_commits'] = row_commits(data)
    results['disagreements'] = disagreements(results)
    results['completeness'] = complete
    if from_data:
        commit, subject = data_commit([f for pair in paths.values() for f in pair])
        int_files = [intermittency_path(data, m, b) for m in INTERMITTENCY_MODELS
                     for b in (3, 4)]
        int_commit, int_subject = data_commit(int_files)
        results['from_data'] = {'data_commit': commit, 'data_subject': subject,
                                's1_rows': previous['s1_rows']}
        missing = [f'{m} b{b}' for m in INTERMITTENCY_MODELS for b in (3, 4)
                   if not int_series.get((m, b))]
        results['provenance'] = (
            '## Provenance\n\n'
            f'This report re-derives the verdicts of the sweep tables in `data/` (committed '
            f'in {commit}: {subject}) by the rules above without simulating: each '
            f'static-start point\'s '
            f'confidence and 0-1 K come again from its stored evidence and its window-B returns '
            f'(`evidence.reassess`). Carried unchanged from the previous report: the Figs 4-6 '
            f'verdicts and S1 checks (they use no motion class) and the figures that need runs '
            f'(S1, run-up, Poincaré sections, orbits). Redrawn from the tables: bifurcation '
            f'diagrams, resonance curves, the map'
            + (', the intermittency figures' if len(missing) < len(int_files) else '') + '. '
            + (f'The intermittency series (`data/intermittency_*.csv.gz`, '
               f'{settings["intermittency_returns"]} '
               f'returns every T_eq after {settings["transient_teq"]} T_eq from the static '
               f'equilibrium, at {settings["intermittency_um"][0]:g}-'
               f'{settings["intermittency_um"][-1]:g} µm'
               + ''.join(f'; {m} bearing {b} at {g[0]:g}-{g[-1]:g} µm'
                         for (m, b), g in settings['intermittency_um_by'].items())
               + ') were recorded by a full run or '
               f'`--record-intermittency` and committed in {int_commit} ({int_subject}). '
               if len(missing) < len(int_files) else '')
            + (f'No intermittency series in data/ for {", ".join(missing)}: those parts are '
               f'undecided (`dualrotor reproduce --from-data --record-intermittency` runs '
               f'them). ' if missing else '')
            + f'\n\n{PREVIOUS_ACCOUNT}\n\n'
            + (previous['provenance'] or '(none given)') + '\n')
    timings['figures and verdicts'] = time.perf_counter() - t2
    total = time.perf_counter() - t0
    write_report(out, quick, settings, results, timings, total)
    return out / 'REPORT.md', total


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog='dualrotor reproduce',
        description="Regenerate the paper's figures (default, paper_fit, realistic and identified "
                    'models), the verdict per claim (REPORT.md) and the data (<out>/data, '
                    'resumable).')
    p.add_argument('--quick', action='store_true',
                   help='coarse grids and short transients (a few minutes on 2 cores)')
    p.add_argument('--out', help='output directory (the repository keeps its copy in '
                                 'docs/results)')
    p.add_argument('--from-data', metavar='DIR',
                   help='no simulation: re-derive the verdicts of DIR/data by the current '
                        'rules and rewrite DIR/REPORT.md (carrying what needs runs)')
    p.add_argument('--record-intermittency', action='store_true',
                   help='with --from-data: run and store the intermittency series first')
    p.add_argument('--jobs', type=int, help='worker processes (default: all cores)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.add_argument('--reuse-data', action='store_true',
                   help='run no new sweep points: figures and verdicts from <out>/data as it is')
    args = p.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        print(f'dualrotor reproduce: --jobs must be >= 1, got {args.jobs}', file=sys.stderr)
        return 2
    if bool(args.out) == bool(args.from_data):
        print('dualrotor reproduce: give either --out DIR or --from-data DIR', file=sys.stderr)
        return 2
    if args.record_intermittency and not args.from_data:
        print('dualrotor reproduce: --record-intermittency goes with --from-data',
              file=sys.stderr)
        return 2
    if args.from_data and not (Path(args.from_data) / 'data').is_dir():
        print(f'dualrotor reproduce: --from-data {args.from_data}: no data/ directory there',
              file=sys.stderr)
        return 2
    try:
        report, total = reproduce(args.out or args.from_data, args.quick, args.jobs,
                                  not args.quiet, reuse_only=args.reuse_data,
                                  from_data=bool(args.from_data),
                                  record_intermittency=args.record_intermittency)
    except (OSError, RuntimeError) as exc:
        print(f'dualrotor reproduce: {exc}', file=sys.stderr)
        return 1
    print(f'wrote {report} in {total / S_PER_MIN:.1f} min')
    return 0
