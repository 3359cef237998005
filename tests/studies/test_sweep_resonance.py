"""Resonance sweep with the state carried forward: jump and hysteresis at beta = 0.02.

Known answer: docs/model.md §10, inner-excited, beta = 0.02: the up-sweep climbs to about
615 um at 8700 r/min and jumps down between 8700 and 8800; the down-sweep jumps up between
5700 and 5600 r/min (121 -> 291 um). The up-sweep has to start below the 4600 r/min critical
to climb the bent resonance branch; the down-sweep window only needs to bracket its jump.
"""
import math

import pytest

from dualrotor_ros.studies.sweep import (SweepSpec, grid, jumps, read_rows, run_sweep,
                                         split_curves)

RPM = 2 * math.pi / 60


def test_beta_002_hysteresis_band_matches_the_reference_results(tmp_path):
    up = SweepSpec('S3-I', 'drive.inner_speed', grid(4000 * RPM, 8900 * RPM, 100 * RPM),
                   (0.02,), directions=('up',), name='s3i')
    down = SweepSpec('S3-I', 'drive.inner_speed', grid(5300 * RPM, 6200 * RPM, 100 * RPM),
                     (0.02,), directions=('down',), name='s3i')
    run_sweep(up, tmp_path, jobs=1, progress=False)
    csv_path, _, fig = run_sweep(down, tmp_path, jobs=1, progress=False)
    curves = split_curves(read_rows(csv_path))
    assert fig.exists() and set(curves) == {(0.02, 'up'), (0.02, 'down')}
    up_rows, down_rows = curves[(0.02, 'up')], curves[(0.02, 'down')]
    assert all(r['status'] == 'ok' for r in up_rows + down_rows)

    drop = jumps(up_rows)[0]
    assert drop[:2] == pytest.approx((8700, 8800))
    assert drop[2] == pytest.approx(615, rel=0.02) and drop[3] < 0.5 * drop[2]
    rise = jumps(down_rows)
    assert len(rise) == 1
    assert rise[0] == pytest.approx((5700, 5600, 121, 291), rel=0.02)
    # Hysteresis: inside the band the two directions sit on different branches.
    at = {d: {round(r['value_display']): r['amplitude_xI_um'] for r in rs}
          for d, rs in (('up', up_rows), ('down', down_rows))}
    assert at['up'][6000] > 3 * at['down'][6000]
