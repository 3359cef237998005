"""replay of bags written the way rosbag2 writes them, into a subscriber over real DDS: the
talker bag (metadata v4, Foxy QoS, /rosout with a 10 s lifespan) and the five-file wbag (6074
messages, many sharing a log time); a bag whose message types are not
installed is an error; bad settings and Ctrl-C while the bag loads give one line, no traceback.
"""
import errno
import os
import signal
import subprocess
import threading
import time

import pytest
from support.bagtools import REPO, ros_env, script
from support.rosbag2_bags import WBAG_TOPICS, build, wbag_messages

DOMAINS = {'talker': 101, 'wbag': 102, 'signals': 103, 'errors': 104}


def run_replay(args, domain_id, timeout=60):
    return subprocess.run([script('replay'), *args], env=ros_env(domain_id), capture_output=True,
                          text=True, timeout=timeout, cwd=REPO)


class Subscriber:
    """Subscriptions in this process, on their own context and domain, spun in a thread."""

    def __init__(self, domain_id, topics):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('rosbag2_replay_probe', context=self.context)
        self.received = {name: [] for name in topics}
        self.lock = threading.Lock()
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for name, msg_type in topics.items():
            self.node.create_subscription(msg_type, name, self._callback(name), qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _callback(self, name):
        def on_message(msg):
            with self.lock:
                self.received[name].append(msg)
        return on_message

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for(self, counts, timeout_s=30.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                if all(len(self.received[t]) >= n for t, n in counts.items()):
                    return True
            time.sleep(0.05)
        return False

    def close(self):
        self.running = False
        self.thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        import rclpy
        rclpy.try_shutdown(context=self.context)


def test_replay_talker(tmp_path):
    from rcl_interfaces.msg import Log, ParameterEvent
    from std_msgs.msg import String
    bag = build('talker', tmp_path)
    sub = Subscriber(DOMAINS['talker'], {'/topic': String, '/rosout': Log,
                                         '/parameter_events': ParameterEvent})
    try:
        result = run_replay([bag, '--wait-for-subscribers', '--delay', '0.5', '--rate', '5'],
                            DOMAINS['talker'])
        assert result.returncode == 0, result.stderr
        assert 'replayed 20 messages' in result.stderr
        assert sub.wait_for({'/topic': 10})
        topic = [m.data for m in sub.received['/topic']]
        assert topic == [f'Hello, world! {k}' for k in range(10)]
        # /rosout also carries the replay node's own log lines
        logged = [m.msg for m in sub.received['/rosout'] if m.name == 'minimal_publisher']
        assert logged == [f"Publishing: 'Hello, world! {k}'" for k in range(10)]
    finally:
        sub.close()


def test_replay_five_file_wbag(tmp_path):
    from std_msgs.msg import String
    bag = build('wbag', tmp_path)
    sub = Subscriber(DOMAINS['wbag'], {name: String for name in WBAG_TOPICS})
    try:
        result = run_replay([bag, '--wait-for-subscribers', '--delay', '0.5'], DOMAINS['wbag'])
        assert result.returncode == 0, result.stderr
        assert 'replayed 6074 messages' in result.stderr
        expected = {name: [] for name in WBAG_TOPICS}
        for topic, _, text in wbag_messages():
            expected[topic].append(text)
        assert sub.wait_for({name: len(texts) for name, texts in expected.items()})
        for name in WBAG_TOPICS:
            assert [m.data for m in sub.received[name]] == expected[name]
    finally:
        sub.close()


@pytest.mark.parametrize('name', ['convert_a', 'bag_with_topics_and_service_events'])
def test_nothing_replayable_is_an_error(tmp_path, name):
    bag = build(name, tmp_path)
    result = run_replay([bag], DOMAINS['errors'])
    assert result.returncode == 1
    assert 'Traceback' not in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith('replay: error:')]
    assert len(errors) == 1
    assert f'{bag}: nothing to replay: the message types of every selected topic are not ' \
           'installed' in errors[0]
    types = ['test_msgs/msg/Empty', 'test_msgs/msg/BasicTypes'] if name == 'convert_a' else \
        ['test_msgs/srv/BasicTypes_Event', 'rosbag2_interfaces/msg/WriteSplitEvent']
    assert all(t in errors[0] for t in types)


BAD_SETTINGS = [
    (['--rate', 'nan'], 'rate (--rate) must be a finite number in (0, 1e+06], got nan'),
    (['--rate', 'inf'], 'rate (--rate) must be a finite number in (0, 1e+06], got inf'),
    (['--rate', '0'], 'rate (--rate) must be a finite number in (0, 1e+06], got 0'),
    (['--rate', '-2'], 'rate (--rate) must be a finite number in (0, 1e+06], got -2'),
    (['--rate', '1e300'], 'rate (--rate) must be a finite number in (0, 1e+06], got 1e+300'),
    (['--rate', 'fast'], "argument --rate: invalid float value: 'fast'"),
    (['--start-offset', '-1'], 'start_offset_s (--start-offset) must be a finite number in'),
    (['--start-offset', '60'], 'start_offset_s (--start-offset) 60 s is past the end of'),
    (['--clock', 'nan'], 'clock_hz (--clock) must be a finite number in [0, 10000], got nan'),
    (['--delay', '1e9'], 'delay_s (--delay) must be a finite number in [0, 3600], got 1e+09'),
    (['--ros-args', '-p', 'rate:=abc'], "rate (--rate) must be a number, got 'abc'"),
    (['--ros-args', '--params-file', '/nonexistent/replay.yaml'], '/nonexistent/replay.yaml'),
]


@pytest.fixture(scope='module')
def talker_bag(tmp_path_factory):
    return build('talker', tmp_path_factory.mktemp('talker'))


@pytest.mark.parametrize('args,message', BAD_SETTINGS, ids=[' '.join(a) for a, _ in BAD_SETTINGS])
def test_bad_settings_one_line_naming_the_argument(talker_bag, args, message):
    result = run_replay([talker_bag, *args], DOMAINS['errors'])
    assert result.returncode in (1, 2)
    assert 'Traceback' not in result.stderr
    assert result.stderr.count('\n') == 1, result.stderr
    assert result.stderr.startswith('replay: error: ') and message in result.stderr


def test_missing_and_garbage_bag(tmp_path):
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'not a bag at all\n' * 10)
    for path, problem in ((tmp_path / 'missing', 'no such file'),
                          (garbage, 'not an MCAP file')):
        result = run_replay([str(path)], DOMAINS['errors'])
        assert result.returncode == 1 and 'Traceback' not in result.stderr
        assert result.stderr.count('\n') == 1 and problem in result.stderr


def _open_writer(fifo, timeout_s=30.0):
    """Open the FIFO for writing once the replay process has it open for reading."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno != errno.ENXIO or time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def test_ctrl_c_while_the_bag_loads(tmp_path):
    bag = build('talker', tmp_path)
    meta = os.path.join(bag, 'metadata.yaml')
    text = open(meta, 'rb').read()
    os.remove(meta)
    os.mkfifo(meta)   # loading blocks on it until this test writes the metadata
    replay = subprocess.Popen([script('replay'), bag], env=ros_env(DOMAINS['signals']),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        fd = _open_writer(meta)   # replay is now inside open_bag
        replay.send_signal(signal.SIGINT)
        time.sleep(0.3)
        os.set_blocking(fd, True)
        os.write(fd, text)
        os.close(fd)
        _, stderr = replay.communicate(timeout=60)
    finally:
        if replay.poll() is None:
            replay.kill()
    assert replay.returncode == 0, stderr
    assert 'Traceback' not in stderr and 'KeyboardInterrupt' not in stderr
    assert 'replayed 0 messages (stopped)' in stderr
