"""Property test of the static solve: seeded random parameter sets inside the declared ranges
(ball counts, clearances, contact stiffness, cage phase, support stiffness, cubic term, damping;
ball bearings n = 3/2 and roller bearings n = 10/9 with their own line-contact stiffness)
all start, and each solution is an equilibrium of the independent NumPy model and a minimum of
its potential energy. scripts/statics_property.py runs the same check on 500 sets and more."""
import importlib.util
import os

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_spec = importlib.util.spec_from_file_location(
    'statics_property', os.path.join(REPO, 'scripts', 'statics_property.py'))
statics_property = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(statics_property)

SETS = 40
SEED = 20261215


def _sets(law):
    rng = np.random.default_rng(SEED)
    return [statics_property.random_overrides(rng, law) for _ in range(SETS)]


@pytest.mark.parametrize('index, overrides', list(enumerate(_sets('ball'))))
def test_random_ball_set_starts(index, overrides):
    assert statics_property.check(overrides) is None


@pytest.mark.parametrize('index, overrides', list(enumerate(_sets('roller'))))
def test_random_roller_set_starts(index, overrides):
    assert overrides['bearing_2.contact_exponent'] == pytest.approx(10 / 9)
    assert statics_property.check(overrides) is None


def test_sampler_covers_the_declared_ranges():
    # The property means something only if the draws reach the edges of the ranges.
    draws = _sets('ball') + [statics_property.random_overrides(np.random.default_rng(s))
                             for s in range(200)]
    balls = [d[f'bearing_{b}.n_balls'] for d in draws for b in (1, 2, 3, 4)]
    gaps = [d[f'bearing_{b}.clearance'] for d in draws for b in (1, 2, 3, 4)]
    stiff = [d[f'pedestal_{p}.stiffness'] for d in draws for p in (1, 2, 4)]
    cubic = [d[f'pedestal_{p}.cubic_stiffness'] for d in draws for p in (1, 2, 4)]
    assert min(balls) == 3 and max(balls) == 64
    assert min(gaps) < 2e-6 and max(gaps) > 95e-6
    assert min(stiff) < 2e5 and max(stiff) > 5e9
    assert 0.0 in cubic and max(cubic) > 1e17
    assert len({d['bearing_1.n_balls'] % 2 for d in draws}) == 2   # odd and even counts
