"""Local pool, Dask cluster and resume all give the same rows."""
import csv

import pytest

from dualrotor_ros.studies import sweep
from dualrotor_ros.studies.sweep import COLUMNS, SweepSpec, run_sweep

VALUES = (1e-6, 3e-6)
SAME = [c for c in COLUMNS if c != 'run_s']


def _spec(name, values=VALUES):
    return SweepSpec('S2', 'bearing_3.clearance', values, transient_teq=10, points=12,
                     name=name)


def _rows(path):
    with open(path, newline='') as f:
        return [{k: r[k] for k in SAME} for r in csv.DictReader(f)]


def test_dask_local_cluster_gives_the_same_rows_as_the_local_pool(tmp_path):
    distributed = pytest.importorskip('dask.distributed')
    local_csv, _, _ = run_sweep(_spec('pool'), tmp_path, jobs=2, progress=False)
    # In-process workers on a loopback TCP scheduler: the same Client(address) path as a cluster.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol='tcp', host='127.0.0.1',
                                  dashboard_address=None) as cluster:
        dask_csv, _, _ = run_sweep(_spec('dask'), tmp_path, scheduler=cluster.scheduler_address,
                                   progress=False)
    assert len(_rows(local_csv)) == 2
    assert _rows(local_csv) == _rows(dask_csv)


def test_an_interrupted_sweep_resumes_with_the_missing_rows_only(tmp_path, monkeypatch):
    spec = _spec('resume', VALUES + (5e-6,))
    csv_path, pts_path, _ = run_sweep(spec, tmp_path, jobs=1, progress=False)
    full = _rows(csv_path)
    with open(csv_path) as f:
        lines = f.readlines()
    with open(csv_path, 'w') as f:          # as if killed before the last run finished
        f.writelines(lines[:-1])
    calls = []
    real = sweep.run_task
    monkeypatch.setattr(sweep, 'run_task', lambda t: calls.append(t['value']) or real(t))
    run_sweep(spec, tmp_path, jobs=1, progress=False)
    assert calls == [5e-6]
    assert _rows(csv_path) == full
    run_sweep(spec, tmp_path, jobs=1, progress=False)
    assert calls == [5e-6]


def test_cli_writes_csv_points_and_figure(tmp_path):
    rc = sweep.main(['--parameter', 'bearing_4.clearance', '--start', '0', '--stop', '1e-6',
                     '--step', '1e-6', '--transient-teq', '5', '--points', '8', '--jobs', '1',
                     '--out', str(tmp_path), '--name', 'cli', '--quiet'])
    assert rc == 0
    assert {p.name for p in tmp_path.iterdir()} >= {'cli.csv', 'cli_points.csv.gz', 'cli.png'}
    assert len(_rows(tmp_path / 'cli.csv')) == 2
    assert sweep.main(['--parameter', 'no.such_key', '--start', '0', '--stop', '1',
                       '--step', '1', '--quiet']) == 2
