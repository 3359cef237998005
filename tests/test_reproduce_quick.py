"""SLOW (about 2-3 min on 2 cores): the whole `dualrotor reproduce --quick` into a tmp dir.

This is the CI check of the one-command reproduction: every figure of the set is written for
both models, REPORT.md holds the claim table, and the numbers that have known answers match
them (spec 8.2 critical speeds, spec 8.3 S1 lines, PAPER-FIT's fine classifications, a
hysteresis band for beta = 0.02). It never writes to docs/results.
"""
import re

import pytest

from dualrotor_ros.analysis import reproduce

FIGURES = ['campbell', 'fig04_{m}_s1_inner', 'fig05_{m}_s1_outer', 'fig04_{m}_s1_bearing_spectra',
           'fig06_{m}_waterfall_inner', 'fig06_{m}_waterfall_outer', 'fig06_{m}_orders',
           'fig07a_{m}_bifurcation_b1', 'fig07b_{m}_bifurcation_b2',
           'fig12a_{m}_bifurcation_b3', 'fig12b_{m}_bifurcation_b4', 'fig08_{m}_poincare_b1',
           'fig09_{m}_poincare_b2', 'fig13_{m}_poincare_b3', 'fig14_{m}_poincare_b4',
           'fig10_{m}_orbits_I_b2', 'fig11_{m}_orbits_II_b2', 'fig15_{m}_orbits_I_b3',
           'fig16_{m}_orbits_II_b3', 'fig17_{m}_resonance_inner', 'fig18_{m}_resonance_outer']


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('reproduce_quick')
    assert reproduce.main(['--quick', '--out', str(out), '--jobs', '2', '--quiet']) == 0
    return out, (out / 'REPORT.md').read_text()


def test_every_figure_is_written_for_both_models(quick):
    out, report = quick
    for model in reproduce.MODELS:
        for name in FIGURES:
            stem = name.format(m=model) if '{m}' in name else f'{name}_{model}'
            png = out / f'{stem}.png'
            assert png.exists(), png.name
            assert 5e3 < png.stat().st_size < 400e3, png.name
            assert png.name in report


def test_report_is_marked_quick_and_has_every_section(quick):
    _, report = quick
    assert 'QUICK' in report and 'Wall time' in report
    for heading in ('Paper claims vs this model', 'Critical speeds', 'Figs 4-5', 'Fig 6',
                    'Figs 7-14', 'Figs 17-18'):
        assert f'## {heading}' in report
    claims = report.split('## Paper claims vs this model')[1].split('##')[0]
    assert len(re.findall(r'^\| (a|b|c|d3|d4|e|f) \|', claims, re.M)) == 7


def test_known_answers_in_the_report(quick):
    _, report = quick
    crit = re.search(r'\| default \| inner \| ([\d, ]+) \|', report).group(1)
    speeds = [float(v) for v in crit.split(',')]
    assert speeds == pytest.approx(reproduce.CRITICAL_RPM[('default', 'inner')], rel=0.01)
    s1 = report.split('## Figs 4-5')[1].split('##')[0]
    assert s1.count('| yes /') == 7             # the default model meets spec 8.3 within 5 %
    # Coarse grid, short transient: PAPER-FIT's fine classes still agree by P/Q/C group
    # at most points (A620 is robust: PAPER-FIT section 6).
    groups = re.findall(r'\| \d \| [^|]+ \| (\d+)/(\d+) / (\d+)/(\d+) \|', report)
    assert len(groups) == 8
    agree = sum(int(g[2]) for g in groups[4:])
    total = sum(int(g[3]) for g in groups[4:])
    assert agree >= 0.8 * total
    # 200 r/min steps: the up-sweep leaves the upper branch between 8000 and 9000 r/min.
    chain = re.search(r'\| default \| inner \| 0.02 \| up \| ([\d >-]+) \(', report)
    speeds = [float(v) for v in chain.group(1).split('->')]
    assert 8000 <= speeds[0] < 8800 <= speeds[-1] <= 9000
