"""A real model divergence on the live rig (contact stiffness far too high for a coarse step):
ERROR on diagnostics, no garbage published, nothing more until ~/reset brings it back."""
import time

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from std_srvs.srv import Trigger

from support.rig import (Probe, RigProcess, assert_contiguous, block_samples, rig_diagnostics,
                         stamp_ns)
from dualrotor_ros.contract import topics as T

DOMAIN = 72
STIFF = {f'bearing_{b}__contact_stiffness': 1e13 for b in (1, 2, 3, 4)}
NORMAL = {k: 1.06e10 for k in STIFF}


def test_divergence_reported_and_reset(tmp_path):
    # RK4 at 50 us is stable with the default contacts and blows up with 1e13 N/m^1.5 ones.
    # The step comes from a params file (nested keys are the dotted model names).
    params = tmp_path / 'rig.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'simulation': {'dt': 5e-05}, 'bearing_3': {'clearance': 2e-06}}}}))
    rig = RigProcess(DOMAIN, params_file=str(params))
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        model = probe.rig_info()['parameters']
        assert model['simulation.dt'] == 5e-05 and model['bearing_3.clearance'] == 2e-06
        probe.record(1.0)
        assert all(r.successful for r in probe.set_parameters(**STIFF))
        probe.wait_for(lambda: any(s.level == DiagnosticStatus.ERROR
                                   for s, _ in rig_diagnostics(probe.received)),
                       5.0, 'an ERROR on diagnostics')
        status, values = [d for d in rig_diagnostics(probe.received)
                          if d[0].level == DiagnosticStatus.ERROR][0]
        assert values['model'] == 'diverged' and 'diverged at t =' in status.message
        assert 'reset' in status.message

        # Everything published is finite and within the divergence limit; then nothing.
        blocks = probe.received.get(T.DISPLACEMENT)
        x = np.concatenate([block_samples(m) for _, m in blocks])
        assert np.all(np.isfinite(x)) and np.abs(x).max() < 5e-3
        assert_contiguous(blocks, 100_000)
        n = probe.received.count(T.DISPLACEMENT)
        # Healthy parameters alone do not bring it back: the state is gone.
        assert all(r.successful for r in probe.set_parameters(**NORMAL))
        time.sleep(1.5)
        assert probe.received.count(T.DISPLACEMENT) == n
        assert rig_diagnostics(probe.received)[-1][1]['model'] == 'diverged'
        assert 'diverged at t =' in rig.output()

        # ~/reset: t = 0 again, healthy, publishing.
        probe.clear()
        assert probe.call(Trigger, 'reset', Trigger.Request()).success
        probe.wait_for(lambda: len(rig_diagnostics(probe.received)) >= 2
                       and probe.received.count(T.DISPLACEMENT) > 40, 10.0,
                       'diagnostics and 40 blocks')
        blocks = probe.received.get(T.DISPLACEMENT)
        assert stamp_ns(blocks[0][1]) == 0
        assert_contiguous(blocks, 100_000)
        status, values = rig_diagnostics(probe.received)[-1]
        assert status.level != DiagnosticStatus.ERROR and values['model'] == 'ok'
    finally:
        probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log
