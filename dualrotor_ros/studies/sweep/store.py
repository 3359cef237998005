"""The resumable CSV store of a sweep: read, append as runs finish, sort once complete, count
what is there; and the reading of its rows (jumps, up/down curves).
"""
from __future__ import annotations

import csv
import gzip
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from .spec import TEXT_COLUMNS, SweepSpec, make_tasks, row_key, task_keys


def _open(path, mode):
    path = Path(path)
    if path.suffix == '.gz':
        return gzip.open(path, mode + 't', newline='')
    return open(path, mode, newline='')


def read_rows(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Rows of a sweep CSV as dicts; numeric columns as float (blank -> None)."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return []
    with _open(path, 'r') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k not in TEXT_COLUMNS:
                r[k] = float(v) if v not in ('', None) else None
    return rows


def append_rows(path: Path, columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> None:
    new = not path.exists() or path.stat().st_size == 0
    with _open(path, 'a') as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction='ignore')
        if new:
            w.writeheader()
        w.writerows(rows)
        f.flush()


def sweep_paths(specs: Sequence[SweepSpec],
                out_dir: str | os.PathLike) -> dict[str, tuple[Path, Path, Path]]:
    """{name: (csv, points csv, figure)} of sweeps written to out_dir."""
    out_dir = Path(out_dir)
    paths = {s.name: (out_dir / f'{s.name}.csv', out_dir / f'{s.name}_points.csv.gz',
                      out_dir / f'{s.name}.png') for s in specs}
    if len(paths) != len(specs):
        raise ValueError('sweeps run together need distinct names')
    return paths


def completeness(specs: Sequence[SweepSpec],
                 out_dir: str | os.PathLike) -> dict[str, tuple[int, int]]:
    """{name: (rows present, rows expected)} of sweeps in out_dir."""
    paths = sweep_paths(specs, out_dir)
    out = {}
    for spec in specs:
        have = {row_key(r) for r in read_rows(paths[spec.name][0])}
        want = {k for t in make_tasks(spec) for k in task_keys(t)}
        out[spec.name] = (len(have & want), len(want))
    return out


def _sort_key(row):
    value = float(row['value'])
    sign = -1.0 if row['direction'] == 'down' else 1.0
    beta = float(row['support_beta']) if row['support_beta'] not in ('', None) else -1.0
    speed = float(row['speed']) if row.get('speed') not in ('', None) else -1.0
    index = float(row.get('index') or 0)
    return (row['scenario'], row['parameter'], beta, row['direction'], speed, sign * value,
            index)


def sort_csv(path: Path, columns: Sequence[str]) -> None:
    with _open(path, 'r') as f:
        rows = list(csv.DictReader(f))
    rows.sort(key=_sort_key)
    tmp = path.with_name(path.name + '.tmp')
    with (gzip.open(tmp, 'wt', newline='') if path.suffix == '.gz'
          else open(tmp, 'w', newline='')) as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


# -- results ---------------------------------------------------------------------------------
def jumps(rows: Sequence[dict[str, Any]], amplitude: str = 'amplitude_xI_um',
          min_ratio: float = 1.5) -> list[tuple[float, float, float, float]]:
    """Jumps of a resonance curve: consecutive speeds whose amplitudes differ by > min_ratio.

    rows: one direction, in sweep order. Returns [(rpm_from, rpm_to, amp_from, amp_to)].
    """
    out = []
    for a, b in zip(rows, rows[1:]):
        x, y = a[amplitude], b[amplitude]
        if x and y and max(x, y) / min(x, y) > min_ratio:
            out.append((a['value_display'], b['value_display'], x, y))
    return out


def split_curves(rows: Iterable[dict[str, Any]]
                 ) -> dict[tuple[Any, str], list[dict[str, Any]]]:
    """{(beta, direction): rows in sweep order} of a resonance CSV."""
    curves = {}
    for r in rows:
        curves.setdefault((r['support_beta'], r['direction']), []).append(r)
    for rs in curves.values():
        rs.sort(key=lambda r: r['value'] * (-1 if r['direction'] == 'down' else 1))
    return curves
