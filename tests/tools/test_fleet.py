"""dualrotor fleet: the clock policy's arguments, the fleet file, and three namespaced rigs on one
graph (ROS_DOMAIN_ID 170) addressed by fault, ramp and monitor, with no /clock publisher and
one NS/clock publisher per rig."""
import math
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from support.bagtools import REPO, ros_env, script
from support.domains import DOMAINS
from dualrotor_ros.tools.fleet import FleetError, commands, load_fleet, namespaced

DOMAIN = DOMAINS['test_fleet'][0]
RPM = 2 * math.pi / 60
SPEEDS_RPM = {'/rig_1': 6000.0, '/rig_2': 8000.0, '/rig_3': 10000.0}
DEPTH = 'bearing_1.outer_race_defect_depth'


@pytest.mark.parametrize('argv, expect', [
    (['ramp', '--to-rpm', '5'], ['ramp', '--to-rpm', '5']),
    (['ramp', '--namespace', '/rig_2', '--to-rpm', '5'],
     ['ramp', '--to-rpm', '5', '--ros-args', '-r', '__ns:=/rig_2', '-r', '/clock:=/rig_2/clock']),
    (['fault', '--namespace=/a/b', 'show'],
     ['fault', 'show', '--ros-args', '-r', '__ns:=/a/b', '-r', '/clock:=/a/b/clock']),
    (['rig', '--ros-args', '-r', '__ns:=/rig_a', '-p', 'scenario:=S1'],
     ['rig', '--ros-args', '-r', '__ns:=/rig_a', '-p', 'scenario:=S1', '--ros-args', '-r',
      '/clock:=/rig_a/clock']),
    (['rig', '--ros-args', '-r', '__ns:=/rig_a', '-r', '/clock:=/elsewhere'],
     ['rig', '--ros-args', '-r', '__ns:=/rig_a', '-r', '/clock:=/elsewhere']),
    (['rig', '--namespace', '/rig_a', '--ros-args', '-r', '__ns:=/rig_a'],
     ['rig', '--ros-args', '-r', '__ns:=/rig_a', '--ros-args', '-r', '/clock:=/rig_a/clock']),
])
def test_a_namespace_brings_its_clock(argv, expect):
    assert namespaced(argv) == expect


@pytest.mark.parametrize('argv, words', [
    (['ramp', '--namespace'], 'needs a value'),
    (['ramp', '--namespace', 'rig_2'], 'absolute ROS name'),
    (['ramp', '--namespace', '/rig-2'], 'absolute ROS name'),
    (['ramp', '--namespace', '/rig_2', '--ros-args', '-r', '__ns:=/rig_3'], 'disagree'),
])
def test_a_bad_namespace_is_refused(argv, words):
    with pytest.raises(FleetError, match=words):
        namespaced(argv)


def test_the_tools_refuse_a_bad_namespace_in_one_line():
    for tool in ('ramp', 'fault', 'monitor', 'rig', 'foxglove_server'):
        p = subprocess.run([script(tool), '--namespace', 'no_slash'], capture_output=True,
                           text=True, timeout=60, env=ros_env(DOMAIN))
        assert p.returncode == 2, (tool, p.stderr)
        assert p.stderr.strip().startswith(f'{tool}: error: --namespace must be an absolute')
        assert '\n' not in p.stderr.strip()


def _fleet_file(tmp_path, data):
    path = tmp_path / 'fleet.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('data, words', [
    ({'rigs': [{'colour': 1}]}, 'rigs[0].colour: unknown key'),
    ({'rigs': [{'namespace': 'x'}]}, 'rigs[0].namespace must be an absolute'),
    ({'rigs': [{'namespace': '/a'}, {'namespace': '/a'}]}, 'namespace /a is given to two'),
    ({'rigs': [{'faults': {'bearing_1.clearance_x': 1.0}}]}, 'not a fault parameter'),
    ({'rigs': [{'faults': {DEPTH: -1.0}}]}, f'rigs[0].faults.{DEPTH}'),
    ({'rigs': [{'inner_rpm': float('nan')}]}, 'inner_rpm: must be a finite number'),
    ({'rigs': [{'scenario': 'S9'}]}, "unknown scenario 'S9'"),
])
def test_a_bad_fleet_file_is_refused_in_one_line(tmp_path, data, words):
    with pytest.raises(FleetError) as err:
        load_fleet(_fleet_file(tmp_path, data))
    assert words in str(err.value) and '\n' not in str(err.value)


def test_the_fleet_commands_give_each_rig_its_namespace_and_no_global_clock(tmp_path):
    fleet = load_fleet(_fleet_file(tmp_path, {'rigs': [{'inner_rpm': 6000}, {}]}), rigs=3)
    assert [r['namespace'] for r in fleet] == ['/rig_1', '/rig_2', '/rig_3']
    assert fleet[0]['parameters']['drive.inner_speed'] == pytest.approx(6000 * RPM)
    procs = dict(commands(fleet, recorder='per-rig', out_dir='/tmp/x'))
    kinds = ('rig', 'vibration', 'recorder')
    assert sorted(procs) == sorted(f'{kind}/rig_{i}' for kind in kinds for i in (1, 2, 3))
    for name, argv in procs.items():
        ns = '/' + name.split('/', 1)[1]
        full = namespaced(argv[2:])      # what the process's own main makes of it
        assert f'__ns:={ns}' in full
        if name.startswith('rig'):
            assert f'/clock:={ns}/clock' in full
            assert 'wait_for_subscribers:=true' in argv


# -- three rigs on one graph ---------------------------------------------------------------
@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('fleet')
    path = tmp / 'fleet.yaml'
    path.write_text(yaml.safe_dump({
        'defaults': {'scenario': 'S2'},
        'rigs': [{'namespace': ns, 'inner_rpm': rpm, 'outer_rpm': 1.2 * rpm}
                 for ns, rpm in SPEEDS_RPM.items()]}))
    log = open(tmp / 'fleet.log', 'w+')
    proc = subprocess.Popen([sys.executable, '-m', 'dualrotor_ros', 'fleet', '--fleet',
                             str(path), '--recorder', 'none', '--no-vibration'],
                            env=ros_env(DOMAIN), stdout=log, stderr=subprocess.STDOUT,
                            cwd=REPO, start_new_session=True)
    graph = Graph()
    try:
        graph.wait_rigs(proc, log)
        yield proc, graph
    finally:
        graph.close()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        try:
            code = proc.wait(timeout=40)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            code = proc.wait()
        log.seek(0)
        assert code == 0, log.read()[-3000:]


class Graph:
    """A listener on every rig's joint_states and faults (latched)."""

    def __init__(self):
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.node = rclpy.create_node('fleet_probe', context=self.context)
        self.speed = {}
        self.faults = {}
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        for ns in SPEEDS_RPM:
            self.node.create_subscription(
                JointState, f'{ns}/joint_states',
                lambda m, ns=ns: self.speed.__setitem__(ns, m.velocity[0]), 10)
            self.node.create_subscription(
                String, f'{ns}/faults',
                lambda m, ns=ns: self.faults.__setitem__(ns, yaml.safe_load(m.data)), latched)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            self.executor.spin_once(timeout_sec=0.05)
        return until()

    def wait_rigs(self, proc, log):
        ok = self.spin(240, lambda: len(self.speed) == 3 and len(self.faults) == 3
                       or proc.poll() is not None)
        if not ok or proc.poll() is not None:
            log.seek(0)
            pytest.fail(f'the fleet did not start: {log.read()[-3000:]}')

    def publishers(self, topic):
        return self.node.count_publishers(topic)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def tool(*argv, timeout=120):
    p = subprocess.run([script(argv[0]), *argv[1:]], env=ros_env(DOMAIN), capture_output=True,
                       text=True, timeout=timeout, cwd=REPO)
    return p.returncode, p.stdout, p.stderr


def test_each_rig_runs_at_its_own_speeds_with_its_own_clock_and_no_global_one(fleet):
    _, graph = fleet
    graph.spin(2.0)
    for ns, rpm in SPEEDS_RPM.items():
        assert graph.speed[ns] == pytest.approx(rpm * RPM, rel=1e-9)
        assert graph.publishers(f'{ns}/clock') == 1
        assert graph.publishers(f'{ns}/displacement') == 1
    assert graph.publishers('/clock') == 0
    assert graph.publishers('/displacement') == 0


def test_a_fault_set_on_one_rig_shows_on_that_rigs_faults_only(fleet):
    _, graph = fleet
    code, out, err = tool('fault', '--namespace', '/rig_2', 'set', DEPTH, '5e-6')
    assert code == 0, err
    assert 'rig time' in out
    assert graph.spin(20, lambda: graph.faults['/rig_2']['state'][DEPTH] == 5e-6)
    change = graph.faults['/rig_2']['changes'][-1]
    assert change['parameter'] == DEPTH and change['new'] == 5e-6
    graph.spin(1.0)
    for ns in ('/rig_1', '/rig_3'):
        assert graph.faults[ns]['state'][DEPTH] == 0.0 and graph.faults[ns]['changes'] == []
    code, out, err = tool('fault', '--ros-args', '-r', '__ns:=/rig_2', '--', 'show')
    assert code == 0, err
    assert '5e-06' in out


def test_a_ramp_reaches_only_its_rig(fleet):
    _, graph = fleet
    code, out, err = tool('ramp', '--namespace', '/rig_3', '--to-rpm', '9600',
                          '--rate-rpm-per-s', '400')
    assert code == 0, err
    assert graph.spin(20, lambda: abs(graph.speed['/rig_3'] - 9600 * RPM) < 1e-6)
    graph.spin(1.0)
    for ns in ('/rig_1', '/rig_2'):
        assert graph.speed[ns] == pytest.approx(SPEEDS_RPM[ns] * RPM, rel=1e-9)


def test_the_monitor_shows_the_rig_of_its_namespace(fleet):
    code, out, err = tool('monitor', '--namespace', '/rig_1', '--count', '2', '--plain',
                          timeout=120)
    assert code == 0, err
    assert '6000' in out and '8000' not in out and '10000' not in out
