"""The campaign index: one CSV row per run, appended in one write, read back consistently."""
from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Mapping
from pathlib import Path


from .spec import COLUMNS, FACTORS


# -- the index -------------------------------------------------------------------------------
def _line(row):
    buf = io.StringIO()
    csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction='ignore',
                   lineterminator='\n').writerow(row)
    return buf.getvalue()


def append_row(path: str | os.PathLike, row: Mapping) -> None:
    """One row as one write to a file opened for append: a kill leaves it whole or absent."""
    data = _line(row).encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        if os.fstat(fd).st_size == 0:
            data = (','.join(COLUMNS) + '\n').encode() + data
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def read_index(path: str | os.PathLike) -> dict[str, dict[str, str]]:
    """Rows of an index (text values) keyed by run_id; a torn last line is dropped."""
    path = Path(path)
    if not path.exists():
        return {}
    text = path.read_text()
    if text and not text.endswith('\n'):
        text = text[:text.rfind('\n') + 1]
    rows = {}
    for r in csv.DictReader(io.StringIO(text)):
        if None in r or any(v is None for v in r.values()):
            continue
        rows[r['run_id']] = r
    return rows


def write_index(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """The whole index, sorted by run, written atomically."""
    rows = sorted(rows, key=lambda r: int(r['run']))
    tmp = Path(str(path) + '.tmp')
    with open(tmp, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction='ignore', lineterminator='\n')
        w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def same_run(row: Mapping[str, str], run: Mapping) -> bool:
    """An index row describes this run: the same factors, as the CSV writer spells them."""
    return all(row.get(k) == str(run[k]) for k in ('label', 'group') + tuple(FACTORS))
