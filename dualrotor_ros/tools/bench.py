"""``dualrotor bench``: time the stepping kernel through the block API the rig node uses.

Steps the default S2 case (10000/12000 r/min, clearances 1 um) at dt = 5e-6 s in blocks of the
node's size, reports the median of several repeats (the machine is shared and noisy), and in the
same run times the baseline a user would otherwise write: scipy's DOP853 on the plain-NumPy
right-hand side (``reference.py``) at a tolerance that matches the RK4 accuracy.
``--faults`` times the fault kernel instead: a bearing-1 inner-race defect and a rub ring at the
inner disk that the S2 orbit touches (docs/faults.md).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

from dualrotor_ros.tools.cliargs import int_in_range, positive_float
from dualrotor_ros.model.parameters import (ModelParameters, ParameterError, load_parameters,
                                            scenario_names)
from dualrotor_ros.model.reference import ReferenceModel, solve_reference
from dualrotor_ros.model.simulator import Simulator

# A spall on bearing 1 and a ring the S2 orbit (up to ~110 um from the axis) runs into.
FAULTS = {'bearing_1.inner_race_defect_depth': 5e-6, 'bearing_1.inner_race_defect_width': 0.2,
          'rub_inner.stiffness': 5e6, 'rub_inner.clearance': 1e-4, 'rub_inner.friction': 0.1}


def measure_kernel(params: ModelParameters, block_samples: int, sim_seconds: float, repeats: int,
                   warmup_seconds: float = 0.3) -> tuple[float, list[float], list[float], float]:
    t0 = time.perf_counter()
    sim = Simulator(params)                  # static equilibrium, arrays for the kernel
    sim.advance(1)
    first_call = time.perf_counter() - t0
    # Time the steady orbit, not the start from rest: loaded balls cost more than idle ones.
    sim.run(warmup_seconds, block_samples)
    rates, cpu_rates = [], []
    n_blocks = max(1, int(round(sim_seconds / (block_samples * sim.sample_period))))
    steps = n_blocks * block_samples * sim.steps_per_sample
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        for _ in range(n_blocks):
            sim.advance(block_samples)
        rates.append(steps / (time.perf_counter() - t))
        cpu_rates.append(steps / (time.process_time() - c))
    return first_call, rates, cpu_rates, sim.dt


def measure_baseline(params: ModelParameters, sim_seconds: float) -> float:
    sim = Simulator(params)
    ref = ReferenceModel(params)
    t = time.perf_counter()
    # rtol 1e-9 gives about the RK4 error at dt = 5e-6 (tests/model/test_model_dynamics.py).
    solve_reference(ref, sim.z.copy(), sim_seconds, rtol=1e-9, atol=1e-13)
    return sim_seconds / (time.perf_counter() - t)


def run(scenario: str = 'S2', dt: float = 5e-6, block_samples: int = 200,
        sim_seconds: float = 0.5, repeats: int = 9, baseline_seconds: float = 0.005,
        faults: bool = False) -> dict[str, Any]:
    params = load_parameters(scenario, dict(FAULTS if faults else {}, **{'simulation.dt': dt}))
    first_call, rates, cpu_rates, dt = measure_kernel(params, block_samples, sim_seconds,
                                                      repeats)
    steps = statistics.median(rates)
    rtf = steps * dt
    base_rtf = measure_baseline(params, baseline_seconds)
    return {
        'scenario': scenario,
        'faults': faults,
        'dt': dt,
        'steps_per_second': steps,
        'real_time_factor': rtf,
        'baseline_real_time_factor': base_rtf,
        'speedup_vs_baseline': rtf / base_rtf,
        'steps_per_second_min': min(rates),
        'steps_per_second_max': max(rates),
        # Per second of this process's CPU time: less sensitive to other jobs on the machine.
        'steps_per_cpu_second': statistics.median(cpu_rates),
        'repeats': repeats,
        'block_samples': block_samples,
        'first_call_s': first_call,
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='dualrotor bench', description=__doc__.split('\n')[0])
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--scenario', default='S2', choices=scenario_names())
    # The model's own range for simulation.dt is (0, 1e-4] s; load_parameters checks the rest.
    ap.add_argument('--dt', type=positive_float(1e-4, unit='s'), default=5e-6,
                    help='RK4 step, s (default 5e-6)')
    ap.add_argument('--seconds', type=positive_float(600.0, unit='s'), default=0.5,
                    help='simulated seconds per repeat (at most 600)')
    ap.add_argument('--repeats', type=int_in_range(1, 1000), default=9)
    ap.add_argument('--faults', action='store_true',
                    help='with a bearing-1 spall and a touched rub ring (the fault kernel)')
    args = ap.parse_args(argv)
    try:
        result = run(args.scenario, args.dt, sim_seconds=args.seconds, repeats=args.repeats,
                     faults=args.faults)
    except ParameterError as exc:   # only --dt reaches the model's checks (step-size rules)
        ap.error(f'argument --dt: {exc}')
    if args.json:
        print(json.dumps(result))
        return 0
    r = result
    what = ', bearing-1 spall and rub ring' if r['faults'] else ''
    print(f"scenario {r['scenario']}{what}, dt = {r['dt']:g} s, blocks of "
          f"{r['block_samples']} samples")
    print(f"kernel:   {r['steps_per_second'] / 1e6:.2f} M RK4 steps/s (median of {r['repeats']}; "
          f"{r['steps_per_second_min'] / 1e6:.2f}-{r['steps_per_second_max'] / 1e6:.2f}), "
          f"real-time factor {r['real_time_factor']:.1f}; "
          f"{r['steps_per_cpu_second'] / 1e6:.2f} M steps per CPU second")
    print(f"baseline: solve_ivp DOP853 on the NumPy right-hand side, real-time factor "
          f"{r['baseline_real_time_factor']:.4f}")
    print(f"speed-up: {r['speedup_vs_baseline']:.0f}x; first block (simulator set-up included) "
          f"{r['first_call_s']:.2f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
