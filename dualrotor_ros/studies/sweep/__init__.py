"""Parameter sweeps of the model without ROS: bifurcation diagrams, 2-D maps, resonance curves.

Three kinds (docs/model.md §7):
  * bifurcation: any dotted parameter (default use: a bearing clearance), from up to three
    starts per value. 'static': every value from its own static equilibrium; the first
    ``transient_teq`` equivalent periods are dropped, then ``points`` Poincaré returns (every
    T_eq, full 14-DOF positions) with a Lyapunov estimate (window A); with ``check_transient``
    the run goes on to twice the transient and takes the same number of returns again (window
    B), the Lyapunov run extended over it where lambda is near zero. 'up' / 'down': one run
    through the values in that order, the state (and all phases) carried from value to value
    (continuation), ``continuation_teq`` periods dropped at each. ``evidence.assess`` gives the
    class, its kind and how sure it is.
  * map: the same point protocol over a clearance x inner-speed grid (outer at
    ``speed_ratio``), each point from its own static equilibrium.
  * resonance: a drive speed (``drive.inner_speed`` or ``drive.outer_speed``) stepped up and
    down. At each speed hold ``hold_revs`` turns of rotor I, record the last ``record_revs``;
    the state and the phases carry on to the next speed. Each direction starts from the static
    equilibrium at its own first speed, so jump and hysteresis show.
Independent runs (a point, or one sweep direction) go to a local process pool or a Dask
cluster. Rows go to a tidy CSV as runs finish, so an interrupted sweep resumes where it stopped.
Amplitudes are zero-to-peak (half peak-to-peak over the recorded window), in µm.

The package: ``spec`` (what a sweep is, its tasks), ``runners`` (running a task; local pool
or Dask), ``store`` (the resumable CSV), ``plots`` (figures), ``cli`` (arguments); here the
sweep end to end (``run_sweeps``) and ``main``.
"""
from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from dualrotor_ros.model import ParameterError

from .spec import (COLUMNS, KEY_COLUMNS, POINT_COLUMNS, RPM, SPEED_PARAMETERS, START_NAMES,
                   SweepSpec, TEXT_COLUMNS, UM, display, grid, make_tasks, named_values,
                   refined_grid, row_key, spec_from_named, task_keys)
from .runners import (AMPLITUDE_DOFS, PEDESTAL_DOFS, dask_results, forcing_commensurate,
                      local_results, point_params, run_branch, run_direction, run_point, run_task,
                      section_steps)
from .store import (append_rows, completeness, jumps, read_rows, sort_csv, split_curves,
                    sweep_paths)
from .plots import (BRANCH_STYLE, KIND_STYLE, MAP_KINDS, PARAMETER_WORDS, parameter_label,
                    plot_bifurcation, plot_map, plot_resonance, plot_sweep)
from .cli import (build_parser, scheduler_address_ok, spec_from_args)

__all__ = ['AMPLITUDE_DOFS', 'BRANCH_STYLE', 'COLUMNS', 'KEY_COLUMNS', 'KIND_STYLE', 'MAP_KINDS',
           'PARAMETER_WORDS', 'PEDESTAL_DOFS', 'POINT_COLUMNS', 'RPM', 'SPEED_PARAMETERS',
           'START_NAMES', 'SweepSpec', 'TEXT_COLUMNS', 'UM', 'append_rows', 'build_parser',
           'completeness', 'dask_results', 'display', 'forcing_commensurate', 'grid', 'jumps',
           'local_results', 'main', 'make_tasks', 'named_values', 'parameter_label',
           'plot_bifurcation', 'plot_map', 'plot_resonance', 'plot_sweep', 'point_params',
           'read_rows', 'refined_grid', 'row_key', 'run_branch', 'run_direction', 'run_point',
           'run_sweep', 'run_sweeps', 'run_task', 'scheduler_address_ok', 'section_steps',
           'sort_csv', 'spec_from_args', 'spec_from_named', 'split_curves', 'sweep_paths',
           'task_keys']


def run_sweeps(specs: Sequence[SweepSpec], out_dir: str | os.PathLike, jobs: int | None = None,
               scheduler: str | None = None, progress: bool = True,
               draw: bool = True) -> dict[str, tuple[Path, Path, Path]]:
    """Run (or resume) sweeps in one worker pool; returns {name: (csv, points csv, figure)}.

    Rows already in ``<out_dir>/<name>.csv`` are skipped; new rows are appended as each run
    finishes, and the files are sorted (and the figures drawn, with ``draw``) once everything
    is in.
    """
    from tqdm import tqdm
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = sweep_paths(specs, out_dir)
    done = {name: {row_key(r) for r in read_rows(p[0])} for name, p in paths.items()}
    tasks = []
    for spec in specs:
        tasks += [t | {'name': spec.name} for t in make_tasks(spec)
                  if not set(task_keys(t)) <= done[spec.name]]
    tasks.sort(key=lambda t: 'values' not in t)    # whole-direction runs (longest) first
    jobs = jobs or os.cpu_count() or 1
    # run_task as this package names it, so a caller (a test) can count the runs through it.
    results = (dask_results(tasks, scheduler, run_task) if scheduler
               else local_results(tasks, min(jobs, max(len(tasks), 1)), run_task))
    desc = specs[0].name if len(specs) == 1 else f'{len(specs)} sweeps'
    with tqdm(total=len(tasks), desc=desc, unit='run', disable=not progress,
              file=sys.stderr) as bar:
        for name, rows, point_rows in results:
            csv_path, pts_path, _ = paths[name]
            append_rows(csv_path, COLUMNS, [r for r in rows if row_key(r) not in done[name]])
            point_rows = [p for p in point_rows if row_key(p) not in done[name]]
            if point_rows:
                append_rows(pts_path, POINT_COLUMNS, point_rows)
            bar.update()
    for name, (csv_path, pts_path, fig_path) in paths.items():
        if csv_path.exists():
            sort_csv(csv_path, COLUMNS)
        if pts_path.exists():
            sort_csv(pts_path, POINT_COLUMNS)
        if draw:
            plot_sweep(read_rows(csv_path), read_rows(pts_path), fig_path, title=name)
    return paths


def run_sweep(spec: SweepSpec, out_dir: str | os.PathLike, jobs: int | None = None,
              scheduler: str | None = None, progress: bool = True) -> tuple[Path, Path, Path]:
    """One sweep (see run_sweeps); returns the paths of its CSV, points CSV and figure."""
    return run_sweeps([spec], out_dir, jobs, scheduler, progress)[spec.name]


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        spec = spec_from_args(args)
    except (ParameterError, ValueError) as exc:
        print(f'dualrotor sweep: {exc}', file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    paths = run_sweep(spec, args.out, args.jobs, args.scheduler, progress=not args.quiet)
    print(f'{spec.name}: {time.perf_counter() - t0:.1f} s; wrote '
          + ', '.join(str(p) for p in paths if Path(p).exists()))
    return 0
