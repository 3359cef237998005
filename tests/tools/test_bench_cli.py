"""A successful `dualrotor bench --json` (short: 0.02 s per repeat, 2 repeats): one JSON object
with every key, positive finite rates that agree with each other, and the settings asked for."""
import json
import math
import subprocess
import sys

import pytest
from support.bagtools import REPO

KEYS = {'scenario', 'faults', 'dt', 'steps_per_second', 'real_time_factor',
        'baseline_real_time_factor', 'speedup_vs_baseline', 'steps_per_second_min',
        'steps_per_second_max', 'steps_per_cpu_second', 'repeats', 'block_samples',
        'first_call_s'}
RATES = ('steps_per_second', 'real_time_factor', 'baseline_real_time_factor',
         'speedup_vs_baseline', 'steps_per_second_min', 'steps_per_second_max',
         'steps_per_cpu_second')


@pytest.mark.parametrize('extra', [[], ['--faults', '--scenario', 'S1', '--dt', '1e-5']],
                         ids=['clean', 'faults'])
def test_bench_json(extra):
    result = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'bench', '--json',
                             '--seconds', '0.02', '--repeats', '2', *extra],
                            capture_output=True, text=True, timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1                       # one JSON object, nothing else on stdout
    r = json.loads(lines[0])
    assert set(r) == KEYS
    for key in RATES:
        assert isinstance(r[key], float) and math.isfinite(r[key]) and r[key] > 0, key
    assert math.isfinite(r['first_call_s']) and r['first_call_s'] >= 0
    faults = bool(extra)
    assert (r['scenario'], r['faults'], r['repeats'], r['block_samples']) == \
        ('S1' if faults else 'S2', faults, 2, 200)
    assert r['dt'] == (1e-5 if faults else 5e-6)
    # the derived figures follow from the measured ones
    assert r['real_time_factor'] == pytest.approx(r['steps_per_second'] * r['dt'], rel=1e-12)
    assert r['speedup_vs_baseline'] == pytest.approx(
        r['real_time_factor'] / r['baseline_real_time_factor'], rel=1e-12)
    assert r['steps_per_second_min'] <= r['steps_per_second'] <= r['steps_per_second_max']
