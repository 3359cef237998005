"""``dualrotor campaign SPEC.yaml --out DIR``: many labelled offline runs from one spec.

Each run is a ``dualrotor simulate`` run (the same streams, bag writer and ``faults`` ground
truth) whose scenario, speeds, fault and instruments come from the spec's grids and seeded
distributions. Every run writes ``DIR/bags/run_NNNNN`` and one row of ``DIR/index.csv``.

- Reproducible: every draw comes from the spec's seed and the run's index (never from the worker
  or the clock) and the bags hold no wall-clock time (log times are a fixed epoch plus sim
  time), so the same spec gives the same bags byte for byte on any number of workers.
- Resumable: a bag is written under ``DIR/partial`` and renamed into ``DIR/bags`` when closed;
  its row is appended afterwards as one write. A rerun does only the runs without a row (a bag
  without its row is removed and redone); a spec that differs from the one in ``DIR`` is
  refused.
- Checked first: unknown keys, wrong types, NaN, impossible ranges and a defect wider than a
  bearing's ball spacing 2 pi / n_balls are refused with one line naming the key before any run
  starts; then every run's parameter set is built and checked by the model.

The spec format is in docs/campaigns/README.md; config/campaigns/example.yaml is an example.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from dualrotor_ros.contract.units import S_PER_H

from .index import append_row, read_index, same_run, write_index
from .runs import bag_digest, check_run, fault_changes, run_one, run_overrides
from .spec import (COLUMNS, FACTORS, FAULT_KINDS, INDEX, LOCATIONS, SPEC_COPY, Campaign,
                   CampaignError, load_spec, parse_spec)

__all__ = ['COLUMNS', 'FACTORS', 'FAULT_KINDS', 'INDEX', 'LOCATIONS', 'Campaign', 'CampaignError',
           'bag_digest', 'check_run', 'fault_changes', 'load_spec', 'main', 'parse_spec',
           'prepare', 'read_index', 'run_campaign', 'run_one', 'run_overrides', 'same_run',
           'write_index']


def prepare(campaign: Campaign, out: str | os.PathLike) -> tuple[list[dict], list[dict]]:
    """Check the output directory against the spec and bring the index to a consistent state.
    Returns (all runs, runs still to do)."""
    out = Path(out)
    runs = campaign.runs()
    base_cache = {}
    for run in runs:
        check_run(run, base_cache)
    out.mkdir(parents=True, exist_ok=True)
    spec_copy = out / SPEC_COPY
    if spec_copy.exists():
        if spec_copy.read_text() != campaign.text:
            raise CampaignError(f'{out}: holds a different campaign ({SPEC_COPY}); use another '
                                '--out or remove it')
    else:
        tmp = out / (SPEC_COPY + '.tmp')
        tmp.write_text(campaign.text)
        os.replace(tmp, spec_copy)
    index = out / INDEX
    rows = read_index(index)
    by_id = {r['run_id']: r for r in runs}
    keep = {}
    for rid, row in rows.items():
        run = by_id.get(rid)
        has_bag = row['bag'] == '' or (out / row['bag']).is_dir()
        if run is not None and same_run(row, run) and has_bag:
            keep[rid] = row
    if len(keep) != len(rows) or (index.exists() and not index.read_text().endswith('\n')):
        write_index(index, keep.values())
    todo = [r for r in runs if r['run_id'] not in keep]
    for r in todo:          # a bag without its row: from a killed run, redone
        shutil.rmtree(out / 'bags' / r['run_id'], ignore_errors=True)
    shutil.rmtree(out / 'partial', ignore_errors=True)
    return runs, todo


def run_campaign(campaign: Campaign, out: str | os.PathLike, jobs: int | None = None,
                 scheduler: str | None = None, progress: bool = True) -> dict:
    """Run (or resume) a campaign into ``out``; returns a summary dict."""
    from tqdm import tqdm
    from ..sweep.runners import dask_results, local_results
    out = Path(out)
    runs, todo = prepare(campaign, out)
    jobs = jobs or os.cpu_count() or 1
    tasks = [{'run': r, 'settings': campaign.settings, 'out': str(out.resolve())} for r in todo]
    wall0 = time.perf_counter()
    results = (dask_results(tasks, scheduler, fn=run_one) if scheduler
               else local_results(tasks, min(jobs, max(len(tasks), 1)), fn=run_one))
    index = out / INDEX
    done = []
    with tqdm(total=len(tasks), desc='campaign', unit='run', disable=not progress,
              file=sys.stderr) as bar:
        for row in results:
            append_row(index, row)
            done.append(row)
            bar.update()
    wall = time.perf_counter() - wall0
    rows = read_index(index)
    write_index(index, rows.values())
    shutil.rmtree(out / 'partial', ignore_errors=True)
    workers = 'scheduler' if scheduler else min(jobs, max(len(tasks), 1))
    return {'runs': len(runs), 'done_now': len(done), 'skipped': len(runs) - len(todo),
            'wall_s': wall, 'workers': workers,
            'cpu_s': sum(r['cpu_s'] for r in done), 'sim_s': sum(r['sim_s'] for r in done),
            'failed': sum(1 for r in done if r['status'] != 'ok'), 'index': str(index)}


# -- command line ----------------------------------------------------------------------------
def _parser():
    from dualrotor_ros.tools.cliargs import existing_file, int_in_range, writable_dir
    p = argparse.ArgumentParser(prog='dualrotor campaign', description=__doc__.split('\n')[0])
    p.add_argument('spec', type=existing_file, help='campaign spec (YAML)')
    p.add_argument('--out', type=writable_dir, required=True,
                   help='output directory (bags/, index.csv); a rerun resumes')
    p.add_argument('--jobs', type=int_in_range(1, 1024),
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='Dask scheduler address (e.g. tcp://127.0.0.1:8786)')
    p.add_argument('--dry-run', action='store_true',
                   help='check the spec and list the runs to do, run nothing')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from ..sweep.cli import scheduler_address_ok
    args = _parser().parse_args(argv)
    try:
        if args.scheduler is not None and not scheduler_address_ok(args.scheduler):
            raise CampaignError(f"--scheduler must be a Dask scheduler address such as "
                                f"tcp://127.0.0.1:8786, got '{args.scheduler}'")
        campaign = load_spec(args.spec)
        if args.dry_run:
            runs = campaign.runs()
            cache = {}
            for r in runs:
                check_run(r, cache)
            labels = {}
            for r in runs:
                labels[r['label']] = labels.get(r['label'], 0) + 1
            print(f'{args.spec}: {len(runs)} runs, '
                  f"{sum(r['duration_s'] for r in runs):.1f} s of sim time; labels: "
                  + ', '.join(f'{k} {v}' for k, v in sorted(labels.items())))
            return 0
        summary = run_campaign(campaign, args.out, args.jobs, args.scheduler,
                               progress=not args.quiet)
    except CampaignError as exc:
        print(f'dualrotor campaign: {exc}', file=sys.stderr)
        return 2
    s = summary
    cores = s['workers'] if isinstance(s['workers'], int) else None
    rate = ''
    if s['done_now'] and s['cpu_s'] > 0:
        rate = (f"; {s['done_now'] / (s['cpu_s'] / S_PER_H):.0f} runs and "
                f"{s['sim_s'] / (s['cpu_s'] / S_PER_H):.0f} sim-s per CPU-hour of the runs")
        if cores:
            rate += (f", {s['done_now'] / (s['wall_s'] * cores / S_PER_H):.0f} runs per core-hour "
                     f'on {cores} workers')
    print(f"{s['index']}: {s['runs']} runs ({s['skipped']} already done, {s['done_now']} now "
          f"in {s['wall_s']:.1f} s, {s['failed']} failed){rate}")
    return 1 if s['failed'] else 0
