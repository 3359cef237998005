"""The resonance sweeps' reading for Figs 17-18: the jumps of each sweep (with or without
hysteresis against the opposite sweep) and the speeds of the resonance peaks."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..sweep import jumps, split_curves


def _hysteretic(js, rows, other, amp, min_ratio=1.3):
    """Keep the jumps where the opposite sweep is on another branch at either end: a steep
    flank that both directions trace alike is not a jump."""
    if not other:
        return js
    this = {round(r['value_display']): r[amp] for r in rows}
    back = {round(r['value_display']): r[amp] for r in other}

    def differs(rpm):
        a, b = this.get(round(rpm)), back.get(round(rpm))
        return bool(a and b) and max(a, b) / min(a, b) > min_ratio

    return [j for j in js if differs(j[0]) or differs(j[1])]


def _chains(js):
    """Consecutive jumps in the same sense (8700 -> 8800 -> 8900) as one chain of speeds."""
    chains = []
    for a, b, x, y in js:
        last = chains[-1] if chains else None
        if last and last[0][-1] == a and (last[1][-1] > last[1][-2]) == (y > x):
            last[0].append(b)
            last[1].append(y)
        else:
            chains.append(([a, b], [x, y]))
    return chains


def jump_table(rows: Sequence[dict], excitation: str) -> dict[tuple[float, str], dict]:
    """{(beta, direction): {'chains': [(speeds, amps, hysteretic)], 'jumps': text, 'peak': ...}}"""
    amp = 'amplitude_xI_um' if excitation == 'inner' else 'amplitude_xII_um'
    out = {}
    curves = split_curves(rows)
    for (beta, direction), rs in curves.items():
        other = curves.get((beta, 'up' if direction == 'down' else 'down'), [])
        js = jumps(rs, amp)
        kept = {j[:2] for j in _hysteretic(js, rs, other, amp)}
        chains = []
        for speeds, amps in _chains(js):
            hyst = any(step in kept for step in zip(speeds, speeds[1:]))
            chains.append((speeds, amps, hyst))
        peak = max(rs, key=lambda r: r[amp] or 0)
        out[(beta, direction)] = {
            'chains': chains,
            'jumps': '; '.join(' -> '.join(f'{v:.0f}' for v in sp) + ' ('
                               + ' -> '.join(f'{a:.0f}' for a in am) + ' µm)'
                               + ('' if h else ' [same both ways: no hysteresis]')
                               for sp, am, h in chains) or 'none',
            'peak_rpm': peak['value_display'], 'peak_um': peak[amp],
            'peak': f"{peak[amp]:.1f} µm at {peak['value_display']:.0f}"}
    return out


def resonance_peaks(rows: Sequence[dict], excitation: str, beta: float = 0.0) -> list[float]:
    """Speeds (r/min) of the two largest local maxima of the beta up-sweep."""
    amp = 'amplitude_xI_um' if excitation == 'inner' else 'amplitude_xII_um'
    rs = split_curves(rows).get((beta, 'up'), [])
    a = np.array([r[amp] or 0.0 for r in rs])
    idx = [i for i in range(1, len(a) - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1]]
    idx = sorted(sorted(idx, key=lambda i: -a[i])[:2])
    return [rs[i]['value_display'] for i in idx]
