"""Verdicts: one rule per claim of the paper (``claim_a`` ... ``claim_e18``), the counts of firm
points they use, the jump tables and the agreement with the reference runs.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dualrotor_ros.analysis.chaos import Intermittency, intermittency
from dualrotor_ros.contract.units import M_PER_UM, NM_PER_M

from ..evidence import base_difference, group, reassess
from ..sweep import row_key
from .data import Carried, claim_texts
from .regime import HIGH_RPM, LOW_RPM
from .settings import MODELS, NOT_RUN, PERIODIC, REFERENCE_RUN, RULES, SINGLE, UM

# (text, passed: True / False / None (undecided) / NOT_RUN, exclusive) of one part of a claim.
Part = tuple[str, bool | str | None, bool]

NM_PER_UM = NM_PER_M * M_PER_UM


def by_direction(rows: Sequence[dict], direction: str) -> list[dict]:
    return sorted([r for r in rows if r['direction'] == direction],
                  key=lambda r: r['value_display'])


def intermittency_onset(rows: Sequence[dict]) -> float | None:
    """Clearance (µm) where the periodic motion the paper reports at 2 µm is lost: midway
    between the last static-start firm periodic point (any period) of the periodic run
    through or below 2 µm and the next point; None without such a run."""
    rs = [r for r in rows if r['status'] == 'ok']
    if not rs:
        return None

    def periodic(k):
        return rs[k].get('vclass') in PERIODIC

    i = min(range(len(rs)), key=lambda k: abs(rs[k]['value_display'] - 2.0))
    if not periodic(i):
        below = [k for k in range(i) if periodic(k)]
        if not below:
            return None
        i = below[-1]
    while i + 1 < len(rs) and periodic(i + 1):
        i += 1
    if i + 1 == len(rs):
        return None
    return 0.5 * (rs[i]['value_display'] + rs[i + 1]['value_display'])


class MissingSeries(str):
    """Why the intermittency test could not run for want of data (the part is undecided)."""


def intermittency_result(series: Mapping[float, np.ndarray],
                         onset: float | None) -> Intermittency | str:
    """analysis.chaos.intermittency on the (x_I, y_I) series in µm, or why not (a string; a
    MissingSeries when the recorded series do not reach past the onset)."""
    if onset is None:
        return 'no loss of periodic motion near 2 µm in the bifurcation data'
    past = {c: x * UM for c, x in series.items() if c > onset}
    if not past:
        return MissingSeries(f'no recorded series past the onset {onset:g} µm '
                             f'(they end at {max(series, default=0.0):g} µm)')
    return intermittency(past, onset)


# -- verdicts ---------------------------------------------------------------------------------
def verdict(parts: Sequence[Part]) -> str:
    """parts: [(text, passed, exclusive)], passed True / False / None (undecided: weak points
    stand where firm ones would decide) / NOT_RUN. An exclusive part that fails (the model
    firmly shows what the paper rules out) makes it 'contradicted'; a part whose runs do not
    exist makes it 'untested'; 'reproduced' needs every part to hold."""
    if any(p[2] and p[1] is False for p in parts):
        return 'contradicted'
    if any(p[1] == NOT_RUN for p in parts):
        return 'untested'
    n_ok = sum(p[1] is True for p in parts)
    if parts and n_ok == len(parts):
        return 'reproduced'
    return 'partly reproduced' if n_ok else 'not reproduced'


def parts_text(parts: Sequence[Part]) -> str:
    mark = {True: 'yes', False: 'no', None: 'undecided', NOT_RUN: 'not run'}
    return '; '.join(f'{t}: {mark[ok]}' for t, ok, _ in parts)


def verdict_class(row: dict, late: np.ndarray | None, two_windows: bool) -> str:
    """'P1', 'Pn', 'QP', 'C' for a firm static-start point, 'weak' otherwise; re-derives the
    row's confidence and K01 from its stored evidence and window-B returns late (n, 4) m
    (evidence.reassess), so the rules apply alike to fresh runs and to committed tables."""
    if row.get('status') != 'ok' or not row.get('class'):
        return 'weak'
    row['confidence'], row['K01'] = reassess(row, late, two_windows)
    if row['confidence'] != 'firm':
        return 'weak'
    g = group(row['class'])
    if g == 'P':
        return 'P1' if int(row['period'] or 0) == 1 else 'Pn'
    if g == 'F':                   # a forced torus: one smeared point, or several
        return 'P1' if late is not None and base_difference(late[:, 0])[1] == 1 else 'Pn'
    return {'Q': 'QP', 'C': 'C'}.get(g, 'weak')


def select(rows: Sequence[dict], lo: float = -1e9, hi: float = 1e9) -> list[dict]:
    """The rows whose clearance (display units) lies in [lo, hi]."""
    return [r for r in rows if lo - 1e-9 <= r['value_display'] <= hi + 1e-9]


def fraction(rows: Sequence[dict], classes: Sequence[str]) -> float:
    """The share of rows whose verdict class is in classes (NaN for no rows)."""
    return (sum(r['vclass'] in classes for r in rows) / len(rows)) if rows else float('nan')


def census(rows: Sequence[dict]) -> str:
    """'P1 a, Pn b (P2 x2, P4 x3), QP c, C d, weak e' of the rows' verdict classes."""
    n = {k: sum(r['vclass'] == k for r in rows) for k in ('P1', 'Pn', 'QP', 'C', 'weak')}
    pn = {}
    for r in rows:
        if r['vclass'] == 'Pn':
            lab = r['class'] if group(r['class']) == 'P' else 'QPf'
            pn[lab] = pn.get(lab, 0) + 1
    pn_text = (' (' + ', '.join(f'{k} ×{v}' for k, v in sorted(pn.items())) + ')') if pn else ''
    return (f'firm P1 {n["P1"]}, Pn {n["Pn"]}{pn_text}, QP {n["QP"]}, C {n["C"]}; '
            f'weak {n["weak"]}')


def longest_run(rows: Sequence[dict], classes: str | Sequence[str]
                ) -> tuple[int, tuple[float, float] | None]:
    """(length, (first, last) value) of the longest run of consecutive points in classes."""
    classes = (classes,) if isinstance(classes, str) else classes
    best, cur, start, best_span = 0, 0, None, None
    for r in rows:
        if r['vclass'] in classes:
            cur += 1
            start = r['value_display'] if cur == 1 else start
            if cur > best:
                best, best_span = cur, (start, r['value_display'])
        else:
            cur = 0
    return best, best_span


def chaos_threshold(rows: Sequence[dict], window_um: float = 1.0,
                    frac: float = 0.7) -> float | None:
    """Smallest clearance from which at least frac of the points within window_um are firm
    chaos (the point itself firm chaos); None if never."""
    for r in rows:
        if r['vclass'] != 'C':
            continue
        win = select(rows, r['value_display'], r['value_display'] + window_um)
        if len(win) >= 3 and fraction(win, ('C',)) >= frac:
            return r['value_display']
    return None


def first_not(rows: Sequence[dict], classes: Sequence[str],
              above: float = -1.0) -> tuple[float | None, str]:
    r = next((r for r in rows if r['value_display'] >= above and r['vclass'] not in classes),
             None)
    return (r['value_display'], r['class'] + ('' if r['vclass'] != 'weak' else ', weak')) \
        if r else (None, '')


def _fmt(v, unit=' µm'):
    return 'none' if v is None else f'{v:g}{unit}'


def _span(s):
    return f', {s[0]:g}-{s[1]:g} µm' if s else ''


def _frac_ok(rows, classes, need):
    """True when the firm points of ``classes`` make the fraction ``need``; None (undecided)
    when they do not but the weak points could; False otherwise."""
    if rows and fraction(rows, classes) >= need:
        return True
    if rows and fraction(rows, tuple(classes) + ('weak',)) >= need:
        return None
    return False


def _single_part(rows, where):
    f_1 = fraction(rows, SINGLE)
    return (f'single-point periodic (P1) {where} ({f_1:.0%} of {len(rows)}: {census(rows)})',
            _frac_ok(rows, SINGLE, RULES['periodic_frac']), False)


def claim_b(rows: Sequence[dict]) -> tuple[list[Part], dict]:
    lo = select(rows, hi=2.0 - 1e-6)
    thr = chaos_threshold(rows)
    onset, onset_cls = first_not(rows, SINGLE)
    tol = RULES['threshold_tol_um']
    ok = onset is not None and abs(onset - 2.0) <= tol
    if onset is not None and onset_cls.endswith('weak'):
        # A weak point cannot place the onset: the loss of P1 is firm only at the first firm
        # point of another class; before 2 µm - tol that fails the part, else undecided.
        firm_off = next((r['value_display'] for r in rows
                         if r['vclass'] not in SINGLE + ('weak',)), None)
        ok = False if firm_off is not None and firm_off < 2.0 - tol else None
    qp, span = longest_run(select(rows, 0, thr if thr is not None else 1e9), 'QP')
    top = select(rows, 0.8 * rows[-1]['value_display'])
    f_c = fraction(top, ('C',))
    parts = [_single_part(lo, 'below 2 µm'),
             (f'first point that is not firm P1 {_fmt(onset)}'
              + (f' ({onset_cls})' if onset_cls else '')
              + f' within ±{tol:g} µm of 2 µm', ok, False),
             (f'quasi-periodic stage before chaos (longest firm QP run {qp} points{_span(span)})',
              qp >= RULES['qp_run'], False),
             (f'chaos at the top 20 % of the range (firm C {f_c:.0%}; chaos threshold '
              f'{_fmt(thr)})', _frac_ok(top, ('C',), RULES['chaos_frac']), False)]
    return parts, {'threshold': thr, 'qp_run': qp}


def claim_c(rows: Sequence[dict]) -> tuple[list[Part], dict]:
    lo = select(rows, hi=5.0 - 1e-6)
    qp1, s1 = longest_run(select(rows, 5.0, 18.0), 'QP')
    p20, s20 = longest_run(select(rows, 18.0, 22.0), SINGLE)
    pn20, sn20 = longest_run(select(rows, 18.0, 22.0), PERIODIC)
    qp2, s2 = longest_run(select(rows, 20.0, 28.0), 'QP')
    top = select(rows, 28.0)
    f_c = fraction(top, ('C',))
    thr = chaos_threshold(rows)
    parts = [_single_part(lo, 'below 5 µm'),
             (f'QP band after 5 µm (longest firm QP run {qp1}{_span(s1)})',
              qp1 >= RULES['qp_run'], False),
             (f'periodic again near 20 µm (longest firm P1 run in 18-22 µm: {p20}{_span(s20)};'
              f' firm periodic of any period: {pn20}{_span(sn20)})', p20 >= 2, False),
             (f'QP again in 20-28 µm (longest firm QP run {qp2}{_span(s2)})',
              qp2 >= RULES['qp_run'], False),
             (f'chaos at 28-30 µm (firm C {f_c:.0%}; chaos threshold {_fmt(thr)})',
              _frac_ok(top, ('C',), RULES['chaos_frac']), False)]
    return parts, {'threshold': thr, 'qp_run': qp1}


def claim_d(rows: Sequence[dict]) -> tuple[list[Part], dict]:
    lo = select(rows, hi=2.0)
    hi = select(rows, 3.5 + 1e-6)
    f_c = fraction(hi, ('C',))
    thr = chaos_threshold(rows)
    mid = select(rows, 2.0 + 1e-6)
    f_q = fraction(mid, ('QP',))
    qp, span = longest_run(select(rows, 2.0, thr if thr is not None else 1e9), 'QP')
    # Between 2 µm and the threshold the route is decided by firm points only.
    route = select(rows, 2.0 + 1e-6, thr if thr is not None else 1e9)
    f_weak = fraction(route, ('weak',))
    if f_q > RULES['qp_none_frac'] or qp >= RULES['qp_run']:
        direct = False
    elif thr is None or f_weak > RULES['qp_none_frac']:
        direct = None
    else:
        direct = True
    parts = [_single_part(lo, 'at and below 2 µm'),
             (f'chaos above 3.5 µm (firm C {f_c:.0%} of {len(hi)}; threshold {_fmt(thr)})',
              _frac_ok(hi, ('C',), RULES['chaos_frac']), False),
             (f'directly: no QP stage (firm QP {f_q:.0%} of the points above 2 µm, longest run '
              f'{qp}; weak {f_weak:.0%} of the {len(route)} points from 2 µm to the threshold)',
              direct, True)]
    return parts, {'threshold': thr, 'qp_run': qp, 'direct': direct}


def intermittency_part(res: Intermittency | str | None) -> Part:
    """Type-I intermittency: analysis.chaos.intermittency on the recorded return series."""
    if res is None:
        return ('intermittency: no return series past the onset in the data', None, False)
    if isinstance(res, MissingSeries):
        return (f'intermittency: {res}', None, False)
    if isinstance(res, str):
        return (f'intermittency: {res}', False, False)
    n = len(res.distance)
    if n:
        periods = ', '.join(f'P{k}' for k in sorted(set(int(k) for k in res.period)))
        used = (f'{n} clearance(s) with 5 or more complete laminar phases at ε '
                f'{res.distance.min():.2g}-{res.distance.max():.2g} µm, base period {periods}, '
                f'mean laminar length {res.mean_length.min():.1f}-{res.mean_length.max():.1f} '
                f'returns, laminar fraction {res.fraction[0]:.2f} → {res.fraction[-1]:.2f}, '
                f'median CV of the lengths {np.median(res.length_cv):.2f}')
    else:
        used = 'no clearance with 5 complete laminar phases'
    if res.settling:
        used += ('; left out, still converging to an orbit: '
                 + ', '.join(f'{v:g}' for v in res.settling) + ' µm')
    exp = ('exponent not fitted (fewer than 3 such clearances)' if not np.isfinite(res.exponent)
           else f'fitted exponent {round(res.exponent, 2) + 0.0:.2f} ± {res.exponent_err:.2f} '
           '(type I: 0.5)')
    checks = ', '.join(f'{k} {"yes" if v else "no"}' for k, v in res.checks.items())
    return (f'intermittency past the onset {res.onset:g} µm ({used}; {exp}'
            + (f'; {checks}' if checks else '') + ')', res.type_i, False)


def claim_routes(model: str, res: dict) -> list[Part]:
    thr = {b: res['claim_info'][b]['threshold'] for b in res['claim_info']}
    qp = {b: res['claim_info'][b]['qp_run'] for b in res['claim_info']}
    inner = [b for b in (1, 2) if b in thr]
    outer = [b for b in (3, 4) if b in thr]
    parts = [(f'bearings 1/2 through QP (longest firm QP runs '
              f'{", ".join(str(qp[b]) for b in inner)})',
              all(qp[b] >= RULES['qp_run'] for b in inner), False)]
    if outer:
        # The "directly" part of claim_d per bearing: undecided where weak points stand
        # between 2 µm and the threshold.
        direct = [res['claim_info'][b].get('direct') for b in outer]
        both = (False if False in direct else None if None in direct else True)
        parts.append((f'bearings 3/4 directly (longest firm QP runs '
                      f'{", ".join(str(qp[b]) for b in outer)}; thresholds '
                      f'{", ".join(_fmt(thr[b]) for b in outer)}; no QP stage by the '
                      f'Figs 12-14 rule: '
                      + ', '.join({True: 'yes', False: 'no', None: 'undecided'}[d]
                                  for d in direct) + ')', both, False))
        t_in = [thr[b] for b in inner]
        t_out = [thr[b] for b in outer]
        known = all(t is not None for t in t_in + t_out)
        parts.append((f'chaos thresholds of bearings 1/2 ({", ".join(_fmt(t) for t in t_in)}) '
                      f'above those of 3/4 ({", ".join(_fmt(t) for t in t_out)})',
                      known and min(t_in) > max(t_out), False))
    else:
        parts.append(('bearings 3/4 (no sweep on this model)', NOT_RUN, False))
    return parts


def claim_a(model: str, s1: dict) -> list[Part]:
    vcl = s1['vc_lines']
    present = all(a > 1e-4 for _, a in vcl.values())
    thr = RULES['nonrepeat_periodic']
    cl, teq = s1['closure'], s1['nonrepeat_teq']

    def at(rotor):
        return '; '.join(f'every {n} period ({p:.3g} s) {r:.3f}' for n, (r, p) in
                         cl[rotor].items())
    parts = [('VC line of each bearing in its deflection (' + ', '.join(
        f'b{b} {a * NM_PER_UM:.2g} nm at {f:.3g} Hz' for b, (f, a) in vcl.items()) + ')', present,
        False),
        (f'inner rotor a closed orbit over the VC period of bearings 1/2 (e = '
         f'{s1["eccentricity_um"]:g} µm; non-closure = RMS change of (x, y) between samples '
         f'one period apart over twice the orbit\'s RMS radius, closed below {thr:g}: '
         f'{at("inner")})', all(r < thr for r, _ in cl['inner'].values()), False),
        (f'outer rotor quasi-periodic: not closed over the VC period of bearing 3 nor of '
         f'bearing 4, nor over T_eq = {s1["t_eq_s"]:g} s, which every line shares on '
         f'commensurate geometry (non-closure at least {thr:g}: {at("outer")}; T_eq '
         f'{teq["outer"]:.3f})',
         all(r >= thr for r, _ in cl['outer'].values()) and teq['outer'] >= thr, False)]
    if s1['measured']:
        n_ok = sum(m[4] for m in s1['measured'])
        parts.append((f'reconstruction line amplitudes within ±5 % ({n_ok}/{len(s1["measured"])})',
                      n_ok == len(s1['measured']), False))
    return parts


def claim_f(fig6: dict) -> list[Part]:
    """Sums of the tracked line amplitudes (each VC line and f_VC ± k f_I, f_VC ± k f_II,
    k = 1, 2, as orders of N1 and N2), median below LOW_RPM and above HIGH_RPM of N1."""
    s, g = fig6['summary'], RULES['order_growth']

    def factor(rotor, key):
        lo, hi = s[rotor][key]
        return hi / lo if lo > 0 else float('inf')

    def split(rotor):
        return (f'VC lines ×{factor(rotor, "vc"):.2g}, combinations ×'
                f'{factor(rotor, "comb"):.2g}')
    gi, go = factor('inner', 'total'), factor('outer', 'total')
    (li, hi_i), (lo_o, hi_o) = s['inner']['total'], s['outer']['total']
    undecided = not all(np.isfinite([li, hi_i, lo_o, hi_o]))
    return [(f'VC and combination lines grow with speed in rotor I (sum of the tracked lines '
             f'f_VC, f_VC ± k f_I, f_VC ± k f_II, k = 1, 2, in windows of {fig6["revs"]} inner '
             f'turns, e = {fig6["eccentricity_um"]:g} µm; median below {LOW_RPM:g} r/min '
             f'{li:.2g} µm, above {HIGH_RPM:g} r/min {hi_i:.2g} µm: ×{gi:.2g}, grows at ×{g:g} '
             'or more; '
             f'{split("inner")}'
             + ('; commensurate geometry: these orders are shaft harmonics m f_I + n f_II too'
                if fig6.get('commensurate') else '') + ')', None if undecided else gi >= g,
             False),
            (f'little change in rotor II (the same sum {lo_o:.2g} -> {hi_o:.2g} µm: ×{go:.2g}, '
             f'little within ×{1 / g:g}-×{g:g}; {split("outer")})',
             None if undecided else 1 / g <= go <= g, False)]


def claim_e17(jt: Mapping[tuple[float, str], dict],
              peaks_by_beta: Mapping[float, Sequence[float]]) -> list[Part]:
    betas = sorted({b for b, _ in jt})
    hyst = {b: [c for d in ('up', 'down') for c in jt.get((b, d), {}).get('chains', [])
                if c[2]] for b in betas}
    band = {}
    for b in betas:
        up = [c for c in jt.get((b, 'up'), {}).get('chains', []) if c[2] and c[1][-1] < c[1][0]]
        down = [c for c in jt.get((b, 'down'), {}).get('chains', [])
                if c[2] and c[1][-1] > c[1][0]]
        if down:
            top = up[0][0][0] if up else None     # None: upper branch to the end of the range
            band[b] = (down[-1][0][-1], top)
    pk = [peaks_by_beta[b] for b in betas if peaks_by_beta.get(b) is not None]
    bend = len(pk) >= 2 and pk[-1] - pk[0] >= RULES['bend_rpm']
    jump = any(hyst[b] for b in betas if b > 0)

    def width(b):
        lo, hi = band[b]
        return float('inf') if hi is None else hi - lo
    widths = [width(b) for b in betas if b in band]
    grows = len(widths) >= 2 and all(w2 >= w1 for w1, w2 in zip(widths, widths[1:]))
    band_text = ', '.join(f'β {b:g}: {band[b][0]:.0f}-'
                          + ('end of range' if band[b][1] is None else f'{band[b][1]:.0f}')
                          for b in betas if b in band) or 'none'
    pk_text = ', '.join(f'β {b:g}: {peaks_by_beta[b]:.0f}' for b in betas
                        if peaks_by_beta.get(b) is not None)
    return [(f'rightward bend (up-sweep peak at {pk_text} r/min)', bend, False),
            ('jump and hysteresis for β > 0', jump, False),
            (f'hysteresis band grows with β ({band_text})', grows, False)]


def claim_e18(jt: Mapping[tuple[float, str], dict],
              peaks0: Sequence[float]) -> tuple[list[Part], float | None]:
    if len(peaks0) < 2:
        return [('two resonance zones found at β = 0', False, False)], None
    boundary = 0.5 * (peaks0[0] + peaks0[1])
    zone = {1: [], 2: []}
    by_beta = {}
    for (b, d), v in sorted(jt.items()):
        for speeds, amps, h in v['chains']:
            if h and b > 0:
                z = 1 if speeds[0] < boundary else 2
                zone[z].append(f'β {b:g} {d} {speeds[0]:.0f}')
                by_beta.setdefault(b, set()).add(z)
    betas = sorted({b for b, _ in jt if b > 0})
    holds = [b for b in betas if by_beta.get(b) == {2}]
    first = [b for b in betas if 1 in by_beta.get(b, ())]
    none = [b for b in betas if b not in by_beta]
    holds_text = ((', '.join(f'{b:g}' for b in holds) or 'none')
                  + f' (of β {", ".join(f"{b:g}" for b in betas)}; first-zone jumps at β '
                  + (', '.join(f'{b:g}' for b in first) or 'none') + '; no hysteretic jump at β '
                  + (', '.join(f'{b:g}' for b in none) or 'none') + ')')
    # The paper gives the picture at one β: it holds where some β > 0 jumps in the second
    # zone only; first-zone jumps at every β with jumps rule it out (exclusive).
    return [(f'jumps at the second critical zone (> {boundary:.0f} r/min: '
             f'{"; ".join(zone[2]) or "none"})', bool(zone[2]), False),
            (f'none at the first at some β (second zone only, as the paper says, at β '
             f'{holds_text})', bool(holds) or not zone[1], True),
            (f'none at the first at every β (< {boundary:.0f} r/min: '
             f'{"; ".join(zone[1]) or "none"})', not zone[1], False)], boundary


def agreement(model: str, b: int, rows: Sequence[dict],
              ref: Mapping[tuple[str, int, float], str]) -> tuple[int, int] | None:
    """(agree, n) by P/Q/C group against the reference fine run at the shared clearances."""
    if model not in REFERENCE_RUN:
        return None
    st = by_direction(rows, 'static')
    agree = n = 0
    for r in st:
        other = ref.get((REFERENCE_RUN[model], b, round(r['value_display'], 6)))
        if other is None or not r['class']:
            continue
        n += 1
        g_ref = 'Q' if other.startswith('QP') else other[:1]
        g_ref = '~' if other == 'P~' else g_ref
        agree += g_ref == group(r['class'])
    return agree, n


def disagreements(results: dict) -> list[str]:
    """Every part of a claim that fails, per model (carried claims: their previous lines)."""
    out = []
    texts = claim_texts()
    for m in MODELS:
        for cid, parts in results['claims'][m].items():
            if isinstance(parts, Carried):
                out += parts.disagreements
                continue
            for text, ok, exclusive in parts:
                if ok is False:
                    out.append(f'**{m}**, {texts[cid][0]}: {text}'
                               + (' (the paper rules this out)' if exclusive else ''))
    return out or ['none found by the rules above']


def static_rows(rows: Sequence[dict], point_rows: Sequence[dict],
                two_windows: bool) -> list[dict]:
    """Static-start rows sorted by value, each with its verdict class ('vclass')."""
    late = {}
    for p in point_rows:
        if p['direction'] == 'static':
            late.setdefault(row_key(p), []).append(
                (p['x_I_um'], p['y_I_um'], p['x_II_um'], p['y_II_um']))
    st = by_direction(rows, 'static')
    for r in st:
        pts = late.get(row_key(r))
        r['vclass'] = verdict_class(r, np.asarray(pts) / UM if pts else None, two_windows)
    return st
