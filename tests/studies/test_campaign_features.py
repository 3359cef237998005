"""campaign_features: defect orders against a bearing maker's data sheet, the features of
simulated bags against what their fault must do, and the classifiers on data whose answer is
known. No score of the example campaign is asserted (that is measured, in docs/campaigns)."""
import csv

import numpy as np
import pytest
import yaml

from dualrotor_ros.model import load_parameters
from dualrotor_ros.studies import campaign as C
from dualrotor_ros.studies import campaign_features as CF

RATIO = 1.2        # S2's outer/inner speed ratio, kept by the `realistic` scenario

# SKF deep-groove ball bearings as the Case Western Reserve University Bearing Data Center's
# data sheet lists them (defect frequencies in multiples of the shaft speed): 6205-2RS JEM
# (bearings 1-3 of `realistic`) BPFI 5.4152, BPFO 3.5848; 6203-2RS JEM (bearing 4) BPFI
# 4.9469, BPFO 3.0530. Bearing 4 turns with rotor II, so in rotor-I orders x 1.2. Bearing 3
# (inner ring on rotor I, outer on rotor II), docs/faults.md: f_c = 0.39828 f_I + 0.60172 x 1.2
# f_I = 1.12034 f_I, BPFI = 9 (f_c - f_I) = 1.0831, BPFO = 9 (1.2 f_I - f_c) = 0.7169.
DATA_SHEET = {(1, 'bpfi'): 5.4152, (1, 'bpfo'): 3.5848, (2, 'bpfi'): 5.4152,
              (2, 'bpfo'): 3.5848, (3, 'bpfi'): 1.0831, (3, 'bpfo'): 0.7169,
              (4, 'bpfi'): 4.9469 * RATIO, (4, 'bpfo'): 3.0530 * RATIO}


def test_defect_orders_are_the_data_sheets_with_both_rings_turning():
    params = load_parameters('realistic')
    for w in (700.0, 1000.0):            # orders do not depend on the speed
        orders = CF.defect_orders(params, w, RATIO * w)
        for key, expected in DATA_SHEET.items():
            assert orders[key] == pytest.approx(expected, rel=3e-4), key


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """A healthy run, an outer-race defect of bearing 1 and a pedestal 2 moved 40 µm in +x,
    all at 8000 r/min for 1 s, present from the start."""
    tmp = tmp_path_factory.mktemp('features')
    common = {'inner_rpm': 8000.0, 'onset_s': 0.0}
    spec = {'seed': 3, 'defaults': {'scenario': 'realistic', 'duration_s': 1.0,
                                    'instruments': 'typical'},
            'groups': [
                {'name': 'healthy', 'set': {'inner_rpm': 8000.0}},
                {'name': 'race', 'set': common | {
                    'fault': 'race', 'location': 'bearing_1.outer_race', 'depth_m': 6e-6,
                    'width_rad': 0.1, 'angle_rad': 0.0}},
                {'name': 'mis', 'set': common | {
                    'fault': 'misalignment', 'location': 'pedestal_2', 'offset_m': 4e-5,
                    'offset_angle_rad': 0.0}}]}
    path = tmp / 'spec.yaml'
    path.write_text(yaml.safe_dump(spec))
    out = tmp / 'out'
    assert C.main([str(path), '--out', str(out), '--jobs', '1', '--quiet']) == 0
    with open(out / 'index.csv', newline='') as f:
        rows = {r['group']: r for r in csv.DictReader(f)}
    return {g: dict(zip(*CF.features(out / r['bag'], settle_s=0.3))) for g, r in rows.items()}


def test_an_outer_race_defect_raises_its_own_envelope_order_at_its_own_pedestal(bags):
    healthy, race = bags['healthy'], bags['race']
    own = 'env_b1_bpfo_p1'
    # at least 3x the healthy rig's prominence at that order (log10 3 = 0.48) ...
    assert race[own] > healthy[own] + np.log10(3)
    # ... and above every other bearing's defect order in the same run
    others = [k for k in race if k.startswith('env_') and k.endswith('_p1')
              and not k.startswith(('env_b1_bpfo', 'env_b2_bpfo'))]
    assert race[own] > max(race[k] for k in others)


def test_a_moved_pedestal_shifts_its_mean_position_by_the_offset(bags):
    healthy, mis = bags['healthy'], bags['mis']
    # docs/faults.md: a horizontal offset of pedestal 2 moves pedestal 2 by the offset
    shift_um = 10 ** mis['mean_abs_x_um_p2'] - 1.0
    assert shift_um == pytest.approx(40.0, rel=0.1)
    assert 10 ** healthy['mean_abs_x_um_p2'] - 1.0 < 2.0     # gravity acts along y
    assert 10 ** mis['mean_abs_x_um_p4'] - 1.0 < 2.0          # the other rotor's support


def test_the_classifiers_separate_clusters_that_are_apart_and_report_recall():
    rng = np.random.default_rng(0)
    centres = {'a': [0, 0, 0], 'b': [4, 0, 0], 'c': [0, 4, 0]}
    X = np.vstack([rng.normal(c, 1.0, (40, 3)) for c in centres.values()])
    y = [k for k in centres for _ in range(40)]
    train = np.arange(len(y)) % 4 != 0
    for fit in (CF.logistic_regression, CF.nearest_centroid):
        pred = fit(X[train], [c for c, t in zip(y, train) if t], X[~train])
        truth = [c for c, t in zip(y, train) if not t]
        # centres 4 sigma apart: the midpoint boundary is 2 sigma away, 2.3 % beyond it
        assert np.mean(np.array(pred) == np.array(truth)) >= 0.9
    m = CF.confusion(['a', 'a', 'b'], ['a', 'b', 'b'], ['a', 'b'])
    assert m.tolist() == [[1, 1], [0, 1]]
    table = CF.markdown(m, ['a', 'b'])
    assert '| a | 1 | 1 | 1/2 |' in table and '| b | . | 1 | 1/1 |' in table


def test_duplicate_feature_columns_are_dropped_once():
    X = np.array([[1.0, 1.0, 2.0], [3.0, 3.0, 4.0]])
    assert CF.distinct_columns(X).tolist() == [0, 2]
