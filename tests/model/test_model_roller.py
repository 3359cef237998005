"""Roller bearings (n = 10/9): their own line-contact stiffness and a step that converges."""
import warnings

import numpy as np
import pytest

from dualrotor_ros.model import Simulator, load_parameters
from dualrotor_ros.model.parameters import StepSizeWarning, stiffest_contact

ROLLERS = {f'bearing_{b}.contact_exponent': 10 / 9 for b in (1, 2, 3, 4)}


def state_after(over, dt, t_end=0.02):
    p = load_parameters('S2', dict(over, **{'simulation.dt': dt, 'simulation.sample_rate': 1e4}))
    sim = Simulator(p)
    sim.run(t_end)
    return sim.z[:14].copy()


def test_rollers_converge_at_the_default_step():
    with warnings.catch_warnings():
        warnings.simplefilter('error', StepSizeWarning)    # the default step is fine for them
        coarse = state_after(ROLLERS, 5e-6)
        fine = state_after(ROLLERS, 2.5e-6)
    scale = np.max(np.abs(fine))
    assert scale > 10e-6
    # Issue 10 saw 4e-3 with the ball's stiffness value; the line-contact law's curvature is
    # singular at first contact, so RK4 converges slowly there but stays at the 1e-4 level.
    assert np.max(np.abs(coarse - fine)) < 2e-4 * scale


def test_the_ball_value_for_a_roller_is_flagged():
    stiff = dict(ROLLERS, **{f'bearing_{b}.roller_contact_stiffness': 1.06e10
                             for b in (1, 2, 3, 4)})
    with pytest.warns(StepSizeWarning, match='simulation.dt = 5e-06 s is too coarse'):
        load_parameters('S2', stiff)
    p = load_parameters('S2', ROLLERS)
    omega, where = stiffest_contact(p.as_dict())
    # Criterion: 20 steps per period of the stiffest contact mode at the default step.
    assert omega * p['simulation.dt'] < 2 * np.pi / 20 and where.startswith('bearing_')
