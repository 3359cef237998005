"""SLOW (a few minutes on 2 cores): the whole `dualrotor reproduce --quick` into a tmp dir.

The CI check of the one-command reproduction: every figure of the set is written for each
model, REPORT.md holds one verdict per claim and model, and for the claims the quick settings
decide as the full run does the verdict equals the committed docs/results/REPORT.md's (a
"reproduced" that turns "contradicted" fails); the tidy CSVs and the 2-D map are there, and the
numbers with known answers match them (critical speeds from the package's reference table, the
S1 lines against docs/model.md §8.3's values written below, the beta = 0.02 hysteresis of §10).
It never writes to docs/results, and runs from a directory outside the repository.
"""
import os
import re

import pytest

from dualrotor_ros.studies import reproduce

COMMON = ['campbell_{m}', 'fig04_{m}_s1_inner', 'fig05_{m}_s1_outer',
          'fig04_{m}_s1_bearing_spectra', 'fig06_{m}_waterfall_inner',
          'fig06_{m}_waterfall_inner_log', 'fig06_{m}_waterfall_outer', 'fig06_{m}_orders',
          'fig07a_{m}_bifurcation_b1', 'fig07b_{m}_bifurcation_b2', 'fig08_{m}_poincare_b1',
          'fig09_{m}_poincare_b2', 'fig10_{m}_orbits_I_b2', 'fig11_{m}_orbits_II_b2']
FULL_SET = ['fig12a_{m}_bifurcation_b3', 'fig12b_{m}_bifurcation_b4', 'fig13_{m}_poincare_b3',
            'fig14_{m}_poincare_b4', 'fig15_{m}_orbits_I_b3', 'fig16_{m}_orbits_II_b3',
            'fig17_{m}_resonance_inner', 'fig17_{m}_resonance_inner_log',
            'fig18_{m}_resonance_outer', 'intermittency_{m}_b3', 'intermittency_{m}_b4']


REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COMMITTED_REPORT = os.path.join(REPO, 'docs', 'results', 'REPORT.md')
# Claims whose parts the quick settings decide as the full run does: Figs 4-5 (the same S1
# runs, 30 s instead of 90 s) and Fig 17 (bend, jump and growth of the hysteresis between the
# two quick betas 0.02 and 0.05, 200 r/min steps). Not decided by them: the clearance claims
# (thresholds within 0.5 µm and runs of 3 QP points need the full 0.1 µm steps, the quick ones
# are 2 µm), Fig 18 (the full run finds first-critical jumps only at beta 0.05-0.1 in a
# 5280-5640 r/min band the quick grid steps over) and Fig 6 (on the default geometry the
# quick run-up ramps at 200 rad/s^2 against the full run's 50, and the tracked sums move with
# it; on real bearing geometry both run the regime's 5 rad/s^2).
DECIDED_BY_QUICK = ('Figs 4-5', 'Fig 17')
VERDICT_CELL = re.compile(r'\*\*(' + '|'.join(sorted(reproduce.VERDICTS, key=len, reverse=True))
                          + r')\*\*')
# docs/model.md §8.3, S1 line amplitudes (µm, single-sided), accepted within ±5 %.
S1_SPEC_UM = {('Delta_1y', 5.333): 0.0202, ('Delta_2y', 5.333): 0.0263,
              ('Delta_3y', 18.667): 0.0091, ('Delta_4y', 9.0): 0.0091,
              ('y_I', 1.667): 0.0141, ('y_I', 2.0): 0.0042, ('y_I', 5.333): 0.024}


def verdicts(report):
    """{(claim, model): verdict word or 'not run'} from a REPORT.md's verdict table."""
    table = report.split('## Verdicts')[1].split('\n\n')[1]
    rows = [r for r in table.splitlines() if r.startswith('| ') and not r.startswith('| claim')]
    out = {}
    for row in rows:
        cells = row.split(' | ')
        claim = cells[0].lstrip('| ').strip()
        for model, cell in zip(reproduce.MODELS, cells[2:]):
            found = VERDICT_CELL.search(cell)
            out[(claim, model)] = found.group(1) if found else (
                'not run' if 'not run on this model' in cell else None)
    return out


def disagreements(quick_report, committed_report):
    committed, got = verdicts(committed_report), verdicts(quick_report)
    return {key: (got.get(key), want) for key, want in committed.items()
            if key[0] in DECIDED_BY_QUICK and got.get(key) != want}


def test_a_flipped_verdict_is_caught():
    committed = open(COMMITTED_REPORT, encoding='utf-8').read()
    assert disagreements(committed, committed) == {}
    decided = [k for k in verdicts(committed) if k[0] in DECIDED_BY_QUICK]
    assert len(decided) == len(DECIDED_BY_QUICK) * len(reproduce.MODELS)
    claim, model = decided[0]
    word = verdicts(committed)[(claim, model)]
    row = next(r for r in committed.splitlines() if r.startswith(f'| {claim} |'))
    cells = row.split(' | ')
    k = 2 + reproduce.MODELS.index(model)
    other = 'contradicted' if word != 'contradicted' else 'reproduced'
    cells[k] = cells[k].replace(f'**{word}**', f'**{other}**', 1)
    flipped = committed.replace(row, ' | '.join(cells))
    assert disagreements(flipped, committed) == {(claim, model): (other, word)}


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('reproduce_quick')
    cwd = os.getcwd()
    os.chdir(tmp_path_factory.mktemp('elsewhere'))      # nothing may depend on the cwd
    try:
        assert reproduce.main(['--quick', '--out', str(out), '--jobs', '2', '--quiet']) == 0
    finally:
        os.chdir(cwd)
    return out, (out / 'REPORT.md').read_text()


def test_every_figure_is_written_for_each_model(quick):
    out, report = quick
    for model in reproduce.MODELS:
        names = COMMON + (FULL_SET if model != 'realistic' else [])
        for name in names:
            png = out / f'{name.format(m=model)}.png'
            assert png.exists(), png.name
            assert 5e3 < png.stat().st_size < 500e3, png.name
            if 'waterfall' not in name and 'log' not in name:
                assert png.name in report, png.name


def test_verdicts_equal_the_committed_report_where_quick_decides(quick):
    _, report = quick
    committed = open(COMMITTED_REPORT, encoding='utf-8').read()
    assert disagreements(report, committed) == {}
    # every claim has a verdict word (or is not run) for every model, as in the committed one
    assert set(verdicts(report)) == set(verdicts(committed))
    assert None not in verdicts(report).values()


def test_report_has_one_verdict_per_claim_and_model(quick):
    _, report = quick
    assert 'QUICK' in report and 'Wall time' in report and 'zero-to-peak' in report
    table = report.split('## Verdicts')[1].split('\n\n')[1]
    rows = [r for r in table.splitlines() if r.startswith('| ') and not r.startswith('| claim')]
    assert len(rows) == 9
    words = '|'.join(reproduce.VERDICTS)
    for row in rows:
        cells = row.split(' | ')[2:]
        assert len(cells) == len(reproduce.MODELS)
        for cell in cells:
            assert re.search(rf'\*\*({words})\*\*', cell) or 'not run on this model' in cell
    assert 'MODEL-SPEC' not in report and 'PAPER-FIT' not in report


def test_known_answers_from_the_reference_tables(quick):
    out, report = quick
    ref = reproduce.critical_reference()
    row = re.search(r'\| default critical speeds, inner-excited \(r/min\) \| ([\d, ]+) \|', report)
    assert [float(v) for v in row.group(1).split(',')] == pytest.approx(
        ref[('default', 'inner')], rel=0.01)
    # S1 lines: the model's value (4 decimals in the report) against the specification
    for model in ('default',):
        rows = re.findall(rf'\| {model} 100/120 r/min: (\S+) at ([\d.]+) Hz \(µm\) \| '
                          r'([\d.]+) \|', report)
        got = {(signal, round(float(hz), 3)): float(value) for signal, hz, value in rows}
        assert set(got) == set(S1_SPEC_UM)
        for key, spec in S1_SPEC_UM.items():
            # ±5 %, plus half a unit of the report's last printed digit
            assert abs(got[key] - spec) <= 0.05 * spec + 0.5e-4, (key, got[key], spec)
    # 200 r/min steps: the up-sweep leaves the upper branch between 8000 and 9000 r/min.
    chain = re.search(r'\| default \| inner \| 0.02 \| up \| ([\d >-]+) \(', report)
    speeds = [float(v) for v in chain.group(1).split('->')]
    assert 8000 <= speeds[0] < 8800 <= speeds[-1] <= 9000


def test_tidy_data_and_the_map_are_written(quick):
    out, report = quick
    data = out / 'data'
    for model in reproduce.MODELS:
        for b in reproduce.S2_BEARINGS[model]:
            rows = reproduce.read_rows(data / f'{model}_S2-b{b}.csv')
            assert {r['direction'] for r in rows} == {'static', 'up', 'down'}
            assert all(r['kind'] for r in rows)
    spec = reproduce.map_spec(reproduce.QUICK)
    rows = reproduce.read_rows(data / f'{spec.name}.csv')
    assert len(rows) == len(spec.values) * len(spec.speeds)
    assert f'{spec.name}.png' in report


def test_bad_arguments_are_refused(capsys, tmp_path):
    assert reproduce.main(['--out', str(tmp_path), '--jobs', '0']) == 2
    assert '--jobs' in capsys.readouterr().err
