"""A/B benchmark of the model kernel: this tree's `Simulator.advance` against another revision's.

    .venv/bin/python benchmarks/bench_kernel_ab.py --against REV [--scenario S2]
        [--set KEY=VALUE ...] [--rounds 40] [--blocks 10] [--block-samples 200]

The other revision's `dualrotor_ros/model/` is taken from git (`git archive`) into a cache
folder of its own (its compiled kernels are kept there: a C kernel is built there, a numba
one, before cf322fe, needs numba installed and is cached there), both simulators get the same
parameters (this tree's loader: REV must take them, i.e. have the same parameter API) and are
warmed up on the steady orbit. Then `--rounds` rounds each time `--blocks` blocks of each, in
alternating order, and the figure is the median over the rounds of the per-round ratio of
times (this tree / REV). Why rounds: this 2-core virtual machine's speed swings by up to 2x
within a minute (other guests on the host); a ratio taken within one round is immune to that,
two runs taken a minute apart are not. The states of the two are compared at the end too: a
change meant to keep the physics must leave only rounding differences.

The figures measured with it, and how to repeat them: docs/performance.md.
"""
import argparse
import importlib
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from dualrotor_ros.tools.cliargs import int_in_range  # noqa: E402
from dualrotor_ros.model.parameters import (  # noqa: E402
    ParameterError, load_parameters, scenario_names)
from dualrotor_ros.model.simulator import Simulator  # noqa: E402

CACHE = os.path.join(os.path.expanduser('~'), '.cache', 'dualrotor_ros', 'bench_kernel_ab')
WARMUP_S = 0.3     # s sim: time the steady orbit, not the start from rest


def revision_model(rev):
    """The model package of revision `rev`, importable as a top-level package; its name."""
    done = subprocess.run(('git', '-C', REPO, 'rev-parse', '--verify', '--quiet',
                           f'{rev}^{{commit}}'), capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f'bench_kernel_ab: --against {rev!r} is not a commit of this repository')
    sha = done.stdout.strip()
    name = f'model_{sha[:12]}'
    root = os.path.join(CACHE, sha[:12])
    if not os.path.isdir(os.path.join(root, name)):
        os.makedirs(CACHE, exist_ok=True)
        tmp = tempfile.mkdtemp(dir=CACHE)
        try:
            archive = subprocess.run(('git', '-C', REPO, 'archive', sha, 'dualrotor_ros/model'),
                                     capture_output=True, check=True).stdout
            subprocess.run(('tar', '-x', '-C', tmp), input=archive, check=True)
            os.makedirs(root, exist_ok=True)
            shutil.move(os.path.join(tmp, 'dualrotor_ros', 'model'), os.path.join(root, name))
        except (subprocess.CalledProcessError, OSError) as exc:
            raise SystemExit(f'bench_kernel_ab: cannot extract the model of {rev}: {exc}')
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    model = os.path.join(root, name)
    if os.path.isdir(os.path.join(model, 'csrc')):
        build = os.path.join(model, 'kernel_build.py')   # a C kernel: build it in its folder
        subprocess.run((sys.executable, build, model), check=True, stdout=subprocess.DEVNULL)
    sys.path.insert(0, root)
    return name


def timed(sim, blocks, block_samples):
    t = time.perf_counter()
    for _ in range(blocks):
        sim.advance(block_samples)
    return time.perf_counter() - t


def run(rev, scenario, overrides, rounds, blocks, block_samples):
    params = load_parameters(scenario, overrides)
    name = revision_model(rev)
    try:
        other = importlib.import_module(f'{name}.simulator').Simulator(params)
    except ModuleNotFoundError as exc:
        raise SystemExit(f'bench_kernel_ab: the model of {rev} needs {exc.name!r} (revisions '
                         f'before the C kernel are numba: pip install numba==0.68.1)')
    except Exception as exc:   # noqa: BLE001 - an older API: say so in one line
        raise SystemExit(f'bench_kernel_ab: the model of {rev} does not take these parameters '
                         f'({type(exc).__name__}: {exc})')
    sims = {'this tree': Simulator(params), rev: other}
    print(f'{scenario}, dt = {params["simulation.dt"]:g} s, {rounds} rounds of {blocks} blocks '
          f'of {block_samples} samples; compiling or loading both kernels ...', flush=True)
    for sim in sims.values():
        sim.run(WARMUP_S, block_samples)
    times = {key: [] for key in sims}
    ratios = []
    for r in range(rounds):
        order = list(sims) if r % 2 else list(sims)[::-1]
        got = {key: timed(sims[key], blocks, block_samples) for key in order}
        for key, t in got.items():
            times[key].append(t / blocks)
        ratios.append(got['this tree'] / got[rev])
    for key, t in times.items():
        print(f'{key:>12}: {statistics.median(t) * 1e3:.3f} ms per block (median; '
              f'{min(t) * 1e3:.3f}-{max(t) * 1e3:.3f})')
    q1, q3 = np.percentile(ratios, [25, 75])
    print(f'this tree / {rev}: {statistics.median(ratios):.3f}x the time (quartiles '
          f'{q1:.3f}-{q3:.3f})')
    n = len(sims['this tree'].z) // 2
    diff = np.max(np.abs(sims['this tree'].z[:n] - other.z[:n]))
    print(f'positions after {WARMUP_S + rounds * blocks * block_samples * other.sample_period:g}'
          f' s sim: largest difference {diff:.3g} m')


def key_value(text):
    key, sep, value = text.partition('=')
    try:
        if not sep:
            raise ValueError
        return key, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected KEY=NUMBER, got {text!r}')


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--against', required=True, help='git revision to compare with (e.g. HEAD)')
    p.add_argument('--scenario', default='S2', choices=scenario_names())
    p.add_argument('--set', type=key_value, action='append', default=[], metavar='KEY=VALUE',
                   help='a model parameter override for both (e.g. bearing_1.n_balls=9)')
    p.add_argument('--rounds', type=int_in_range(1, 10000), default=40)
    p.add_argument('--blocks', type=int_in_range(1, 10000), default=10)
    p.add_argument('--block-samples', type=int_in_range(1, 4096), default=200)
    a = p.parse_args()
    try:
        run(a.against, a.scenario, dict(a.set), a.rounds, a.blocks, a.block_samples)
    except ParameterError as exc:
        p.exit(2, f'bench_kernel_ab: {exc}\n')
    except KeyboardInterrupt:
        p.exit(130)


if __name__ == '__main__':
    main()
