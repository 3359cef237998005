"""The second sweep pass: what the first pass left unsettled, run again longer, and the rows
of both passes merged (a second-pass row replaces the first-pass row of the same key).

* settle: static starts whose window-B returns were still converging
  (``evidence.still_settling``) run again with ``settle_teq`` T_eq dropped;
* branch: continuation with lambda after ``branch_teq`` T_eq at each value, on the bearings
  of ``long_branches``, so a coexisting pair can have two firm members.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..evidence import branch_confidence, group, still_settling
from ..sweep import read_rows, row_key
from .runs import branch_specs, settle_specs
from .settings import S2_BEARINGS, UM

if TYPE_CHECKING:
    from pathlib import Path

    from ..sweep import SweepSpec


def _returns(point_rows):
    """{row key: (n, 4) returns in m} of point rows."""
    pts = {}
    for p in point_rows:
        pts.setdefault(row_key(p), []).append((p['x_I_um'], p['y_I_um'], p['x_II_um'],
                                               p['y_II_um']))
    return {k: np.asarray(v) / UM for k, v in pts.items()}


def unsettled(rows: Sequence[dict], point_rows: Sequence[dict], ratio: float) -> list[float]:
    """Clearances (SI) of static starts still converging: not periodic, not firm chaos, and
    the base-difference rms of window B falling (``still_settling``)."""
    late = _returns([p for p in point_rows if p['direction'] == 'static'])
    out = []
    for r in rows:
        if r['direction'] != 'static' or r['status'] != 'ok' or group(r['class']) == 'P':
            continue
        if group(r['class']) == 'C' and r['confidence'] == 'firm':
            continue
        x = late.get(row_key(r))
        if x is not None and still_settling(x[:, 0], ratio):
            out.append(r['value'])
    return out


def second_specs(model: str, settings: Mapping,
                 first: Mapping[int, tuple[Path, Path]]) -> list[SweepSpec]:
    """The second-pass specs of a model from its first-pass tables {bearing: (csv, pts)}."""
    todo = {}
    for b in S2_BEARINGS[model]:
        csv, pts = first[b]
        todo[b] = unsettled(read_rows(csv), read_rows(pts), settings['settle_ratio'])
    return settle_specs(model, settings, todo) + branch_specs(model, settings)


def merge(rows: Sequence[dict], point_rows: Sequence[dict],
          extra: Iterable[tuple[str, Sequence[dict], Sequence[dict]]]
          ) -> tuple[list[dict], list[dict]]:
    """Rows and point rows with those of each (source, rows, point rows) of ``extra`` in place
    of the rows of the same key; a replaced row carries its ``source``."""
    rows, point_rows = list(rows), list(point_rows)
    for source, new_rows, new_pts in extra:
        keys = {row_key(r) for r in new_rows}
        rows = [r for r in rows if row_key(r) not in keys] + [dict(r, source=source)
                                                              for r in new_rows]
        point_rows = [p for p in point_rows if row_key(p) not in keys] + list(new_pts)
    return rows, point_rows


def firm_pairs(rows: Sequence[dict], point_rows: Sequence[dict],
               coexist: Mapping[float, list[list[str]]]) -> list[float]:
    """Values of ``coexist`` ({value µm: [groups of start names]}) where two or more groups have
    a firm member: a static start by its verdict class, a continuation run of the long branch
    pass by ``evidence.branch_confidence``."""
    late = _returns(point_rows)
    firm = {}
    for r in rows:
        v = round(r['value_display'], 6)
        if r['direction'] == 'static':
            firm[(v, 'static')] = r.get('vclass', 'weak') != 'weak'
        elif r.get('source') == 'branch' and row_key(r) in late:
            firm[(v, r['direction'])] = branch_confidence(r, late[row_key(r)])[0] == 'firm'
    return sorted(v for v, groups in coexist.items()
                  if sum(any(firm.get((v, n), False) for n in g) for g in groups) >= 2)
