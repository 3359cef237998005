"""The live rig's accelerometer and ground-truth topics, seen from another process:
`acceleration` blocks carry exactly the stamps and sample count of `displacement`, one FLOAT64
field per pedestal accelerometer; the latched `faults` topic holds the fault and instrument state
at start-up and after every runtime change of a fault parameter, stamped with the sim time the
change took effect (a block start), and nothing for other or refused changes."""
import time

import numpy as np
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from support.rig import Probe, RigProcess, block_samples, stamp_ns
from dualrotor_ros.contract import topics as T

DOMAIN = 122
ACCELEROMETERS = ['pedestal_1_x', 'pedestal_1_y', 'pedestal_2_x', 'pedestal_2_y',
                  'pedestal_4_x', 'pedestal_4_y']


def test_acceleration_and_faults_on_the_live_rig():
    rig = RigProcess(DOMAIN)
    probe = Probe(DOMAIN)
    try:
        with probe.lock:
            probe.node.create_subscription(
                PointCloud2, T.ACCELERATION, lambda m: probe.received.add(T.ACCELERATION, m),
                QoSProfile(depth=1000))
            probe.node.create_subscription(
                String, T.FAULTS, lambda m: probe.received.add(T.FAULTS, m),
                QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        probe.wait_started(rig)
        probe.wait_for(lambda: probe.received.count(T.FAULTS) > 0, 10.0, 'faults')
        truth = yaml.safe_load(probe.received.get(T.FAULTS)[-1][1].data)
        got = probe.record(2.0)

        # acceleration: the same blocks as displacement, one field per accelerometer, m/s^2.
        disp = {stamp_ns(m): m for _, m in got.get(T.DISPLACEMENT)}
        acc = {stamp_ns(m): m for _, m in got.get(T.ACCELERATION)}
        common = sorted(set(disp) & set(acc))
        assert len(common) >= 0.8 * len(disp) and len(disp) > 40
        for ns in common:
            assert acc[ns].width == disp[ns].width == 200 and acc[ns].height == 1
        m = acc[common[0]]
        assert [f.name for f in m.fields] == ACCELEROMETERS
        assert {f.datatype for f in m.fields} == {8} and not m.is_bigendian
        a = np.concatenate([block_samples(acc[ns]) for ns in common])
        # The pedestals vibrate: finite, non-zero, far below 1000 g.
        assert np.all(np.isfinite(a)) and 0 < np.abs(a).max() < 1e4
        info = probe.rig_info()
        assert [x['name'] for x in info['accelerometers']] == ACCELEROMETERS

        # faults at start-up: the full state, no change yet.
        assert truth['changes'] == [] and truth['state']['bearing_1.inner_race_defect_depth'] == 0

        # A non-fault change and a refused fault change publish nothing new.
        probe.clear()
        assert probe.set_parameters(drive__max_acceleration=40.0)[0].successful
        assert not probe.set_parameters(bearing_1__inner_race_defect_depth=-1e-6)[0].successful
        time.sleep(0.5)
        assert probe.received.count(T.FAULTS) == 0

        # A spall appears mid-run: one new message, the change at a block start.
        before = stamp_ns(probe.received.get(T.DISPLACEMENT)[-1][1])
        assert probe.set_parameters(bearing_1__inner_race_defect_depth=5e-6)[0].successful
        probe.wait_for(lambda: probe.received.count(T.FAULTS) > 0, 5.0, 'a faults update')
        after = stamp_ns(probe.received.get(T.DISPLACEMENT)[-1][1])
        truth = yaml.safe_load(probe.received.get(T.FAULTS)[-1][1].data)
        (change,) = truth['changes']
        assert change['parameter'] == 'bearing_1.inner_race_defect_depth'
        assert change['previous'] == 0 and change['new'] == 5e-6
        t_ns = round(change['time_s'] * 1e9)
        assert before < t_ns <= after + 20_000_000 and t_ns % 20_000_000 == 0
        assert truth['state']['bearing_1.inner_race_defect_depth'] == 5e-6
    finally:
        probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log
