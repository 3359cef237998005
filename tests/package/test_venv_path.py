"""The tests and benchmarks start console scripts from the venv the scripts use: DUALROTOR_VENV
when set (scripts/env.sh), else the repository's .venv."""
import os
import subprocess
import sys

from support.bagtools import REPO

PRINT = {
    'bagtools': 'from support import bagtools; print(bagtools.script("replay"))',
    'test_cli_fuzz': 'import test_cli_fuzz; print(test_cli_fuzz.VENV_BIN + "/replay")',
    'bench_rig': 'import bench_rig; print(bench_rig.INSTALLED_RIG[0][:-3] + "replay")',
}


def scripts_seen(venv):
    env = {k: v for k, v in os.environ.items() if k != 'DUALROTOR_VENV'}
    if venv:
        env['DUALROTOR_VENV'] = venv
    env['PYTHONPATH'] = os.pathsep.join([os.path.join(REPO, 'tests'),
                                         os.path.join(REPO, 'tests', 'tools'),
                                         os.path.join(REPO, 'benchmarks'), REPO])
    seen = {}
    for module, code in PRINT.items():
        result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                                text=True, timeout=120, cwd=REPO)
        assert result.returncode == 0, result.stderr
        seen[module] = result.stdout.strip().splitlines()[-1]
    return seen


def test_dualrotor_venv_moves_the_scripts(tmp_path):
    moved = str(tmp_path / 'elsewhere')
    assert set(scripts_seen(moved).values()) == {os.path.join(moved, 'bin', 'replay')}
    assert set(scripts_seen(None).values()) == {os.path.join(REPO, '.venv', 'bin', 'replay')}


def test_no_test_or_benchmark_hard_codes_the_venv():
    # the repository's own .venv spelled out other than as the DUALROTOR_VENV fallback (a fresh
    # clone's .venv is that clone's business)
    offenders = []
    for top in ('tests', 'benchmarks'):
        for folder, _, names in os.walk(os.path.join(REPO, top)):
            for name in sorted(names):
                if not name.endswith('.py') or name == 'test_venv_path.py':
                    continue
                path = os.path.join(folder, name)
                with open(path, encoding='utf-8') as f:
                    for number, line in enumerate(f, 1):
                        if ("REPO, '.venv'" in line or 'REPO, ".venv"' in line) and \
                                'DUALROTOR_VENV' not in line:
                            offenders.append(f'{os.path.relpath(path, REPO)}:{number}')
    assert not offenders
