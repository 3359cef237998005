"""Reference tables (package data in studies/data), the intermittency series files, and what
``--from-data`` carries from an existing REPORT.md and reads from git about data/.
"""
from __future__ import annotations

import csv
import gzip
import io
import os
import subprocess
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from dualrotor_ros.model import load_scenarios
from dualrotor_ros.model.kernel_build import source_hash

from .settings import MODELS, SCENARIO, UM


def data_rows(name: str) -> list[dict[str, str]]:
    """Rows of a CSV table in studies/data (lines starting with # are comments)."""
    try:
        text = resources.files('dualrotor_ros.studies').joinpath('data', name).read_text()
    except (FileNotFoundError, OSError) as exc:
        raise RuntimeError(f'reference table {name} is missing from the installed package '
                           f'(dualrotor_ros/studies/data): {exc}') from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith('#')]
    return list(csv.DictReader(io.StringIO('\n'.join(lines))))


def s1_expected(model: str) -> list[tuple[str, float, float]]:
    return [(r['signal'], float(r['line_hz']), float(r['amplitude_um']))
            for r in data_rows('s1_expected.csv') if r['model'] == model]


def critical_reference() -> dict[tuple[str, str], tuple[int, ...]]:
    return {(r['model'], r['excitation']): tuple(int(v) for v in r['rpm'].split())
            for r in data_rows('critical_speeds.csv')}


def jump_reference() -> dict[tuple[str, str, float, str], str]:
    return {(r['model'], r['excitation'], float(r['beta']), r['direction']): r['jumps']
            for r in data_rows('jump_reference.csv')}


def reference_classes() -> dict[int, list[tuple[float, float, str]]]:
    return {int(b): [(float(r['lo_um']), float(r['hi_um']), r['label'])
                     for r in data_rows('reference_classes.csv') if int(r['bearing']) == int(b)]
            for b in (1, 2, 3, 4)}


def section_clearances() -> dict[int, tuple[float, ...]]:
    return {int(r['bearing']): tuple(float(v) for v in r['clearances_um'].split())
            for r in data_rows('section_clearances.csv')}


def claim_texts() -> dict[str, tuple[str, str]]:
    return {r['id']: (r['figures'], r['claim']) for r in data_rows('claims.csv')}


def paper_fit_reference() -> dict[tuple[str, int, float], str]:
    """{(run, bearing, gamma0_um): class} of the reconstruction's fine reference runs."""
    return {(r['run'], int(r['bearing']), float(r['gamma0_um'])): r['class']
            for r in data_rows('paper_fit_reference.csv')}


def model_overrides(model: str) -> dict:
    """Dotted overrides that turn the default set into ``model`` (for scenarios other than S2)."""
    if model == 'default':
        return {}
    return dict(load_scenarios()[0][SCENARIO[model]]['set'])


def intermittency_path(data: str | os.PathLike, model: str, b: int) -> Path:
    return Path(data) / f'intermittency_{model}_b{b}.csv.gz'


def write_intermittency(path: str | os.PathLike, series: Mapping[float, np.ndarray]) -> None:
    """Tidy CSV: clearance_um, index, x_I_um, y_I_um (0.1 nm rounding, as the sweep tables)."""
    rows = [{'clearance_um': c, 'index': i, 'x_I_um': round(p[0] * UM, 4),
             'y_I_um': round(p[1] * UM, 4)}
            for c, x in sorted(series.items()) for i, p in enumerate(x)]
    with gzip.open(path, 'wt', newline='') as f:
        w = csv.DictWriter(f, fieldnames=['clearance_um', 'index', 'x_I_um', 'y_I_um'])
        w.writeheader()
        w.writerows(rows)


def read_intermittency(path: str | os.PathLike) -> dict[float, np.ndarray]:
    """{clearance µm: (n, 2) returns in m} of a table written by write_intermittency."""
    path = Path(path)
    if not path.exists():
        return {}
    out = {}
    with gzip.open(path, 'rt', newline='') as f:
        for r in csv.DictReader(f):
            out.setdefault(float(r['clearance_um']), []).append(
                (float(r['x_I_um']) / UM, float(r['y_I_um']) / UM))
    return {c: np.asarray(v) for c, v in out.items()}


CARRIED_CELL = ' (carried from the previous REPORT.md: this claim uses no motion class)'
CARRIED_ROW = ' (carried) |'
PREVIOUS_ACCOUNT = 'The previous report\'s account of how the tables were made:'


@dataclass
class Carried:
    """A claim cell taken from the previous REPORT.md (claims that use no motion class, when
    the runs behind them are not in data/)."""
    cell: str
    disagreements: list


def previous_report(path: str | os.PathLike) -> dict:
    """What --from-data carries from an existing REPORT.md: {(figures, model): cell},
    the disagreement lines per figures label, the S1 known-answer rows, the provenance
    (a report that was itself re-derived gives what it carried: re-running is idempotent)."""
    path = Path(path)
    if not path.exists():
        raise RuntimeError(f'{path} is missing: --from-data re-derives the verdicts of an '
                           'existing report and carries its Figs 4-6 cells')
    text = path.read_text()
    cells, dis, s1_rows = {}, {}, []
    for line in text.splitlines():
        cols = line.split(' | ')
        if line.startswith('| Fig') and len(cols) == 2 + len(MODELS):
            for m, c in zip(MODELS, cols[2:]):
                cells[(cols[0][2:], m)] = c.rstrip(' |').replace(CARRIED_CELL, '')
        elif line.startswith('* **'):
            dis.setdefault(line.split(':')[0], []).append(line[2:])
        elif '100/120 r/min:' in line and line.startswith('| '):
            s1_rows.append(line.replace(CARRIED_ROW, ' |').replace('  |', ' |'))
    if '## Provenance' in text:
        prov = text.split('## Provenance', 1)[1].split('\n', 1)[1]
    else:       # a report of a full run: its header says how and from what it was made
        prov = '\n\n'.join(ln for ln in text.splitlines()
                           if ln.startswith(('Generated by', '**Data**')))
    prov = prov.split(PREVIOUS_ACCOUNT, 1)[-1]
    return {'cells': cells, 'disagreements': dis, 's1_rows': s1_rows,
            'provenance': prov.strip()}


def _git(args, cwd):
    try:
        return subprocess.run(['git', *args], text=True, capture_output=True, check=True,
                              timeout=10, cwd=cwd).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ''


def head_commit() -> str:
    """Short HEAD of the repository the package is run from, the hash of the C kernel's
    sources and how many model or config files differ from HEAD (what computes rows now)."""
    tree = str(resources.files('dualrotor_ros'))    # the package's tree, whatever the cwd
    head = _git(['rev-parse', '--short', 'HEAD'], cwd=tree)
    if not head:
        return 'unknown'
    status = _git(['status', '--porcelain', '--', ':/dualrotor_ros/model', ':/config'],
                  cwd=tree)
    n_dirty = len(status.splitlines())
    return (f'{head} (kernel sha256 {source_hash()[:12]}'
            + (f'; {n_dirty} model/config file(s) edited since' if n_dirty else '') + ')')


PROVENANCE = 'provenance.csv'
PROVENANCE_COLUMNS = ('utc', 'commit', 'sweep', 'rows_added')


def log_rows(data: str | os.PathLike, added: Mapping[str, int], commit: str) -> None:
    """Append {sweep name: rows added} of one sweep pass to data/provenance.csv, with the
    commit that computed them (``head_commit`` when the pass started)."""
    path = Path(data) / PROVENANCE
    new = not path.exists()
    stamp = time.strftime('%Y-%m-%d %H:%M', time.gmtime())
    with open(path, 'a', newline='') as f:
        w = csv.writer(f)
        if new:
            w.writerow(PROVENANCE_COLUMNS)
        w.writerows([(stamp, commit, name, n) for name, n in added.items() if n])


def row_commits(data: str | os.PathLike) -> dict[str, list[tuple[str, int]]]:
    """{sweep name: [(commit, rows)]} of data/provenance.csv ({} without the file)."""
    path = Path(data) / PROVENANCE
    if not path.exists():
        return {}
    out = {}
    with open(path, newline='') as f:
        for r in csv.DictReader(f):
            out.setdefault(r['sweep'], []).append((r['commit'], int(r['rows_added'])))
    return out


def data_commit(files: Iterable[str | os.PathLike]) -> tuple[str, str]:
    """(short commit, subject) of the last commit that changed any of the files."""
    files = [Path(f).resolve() for f in files if Path(f).exists()]
    if not files:
        return 'no file', ''
    cwd = files[0].parent
    names = [str(f) for f in files]
    line = _git(['log', '-1', '--format=%h%x09%s', '--', *names], cwd=cwd)
    if not line:
        return 'an uncommitted copy', 'not in a git repository'
    h, _, subject = line.partition('\t')
    dirty = _git(['status', '--porcelain', '--', *names], cwd=cwd)
    return h + (' (with uncommitted changes)' if dirty else ''), subject[:100]
