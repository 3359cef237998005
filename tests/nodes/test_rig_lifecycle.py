"""The node life cycle shared by every node (dualrotor_ros.nodes.lifecycle): a missing,
unreadable or malformed --params-file, ROS arguments rclpy refuses, and parameter values of the
wrong type or range end in one line naming the problem and a non-zero exit, no traceback;
wait_for_subscribers holds the rig at t = 0; run_tool's exit codes and shutdown, in a real
process."""
import signal
import subprocess
import sys
import time

import pytest
from sensor_msgs.msg import PointCloud2

from support.bagtools import REPO, ros_env, script
from support.rig import Probe, RigProcess, stamp_ns
from dualrotor_ros.contract import topics as T
from dualrotor_ros.nodes import lifecycle

DOMAIN = 120
WAIT_DOMAIN = 121


def run(command, *ros_args, timeout=120):
    return subprocess.run([script(command), '--ros-args', *ros_args], env=ros_env(DOMAIN),
                          cwd=REPO, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def bad_files(tmp_path):
    (tmp_path / 'broken.yaml').write_text('rig: {ros__parameters: [unclosed\n')
    (tmp_path / 'scalar.yaml').write_text('just a line of text\n')
    (tmp_path / 'flat.yaml').write_text('rig:\n  real_time_factor: 2.0\n')
    (tmp_path / 'binary.yaml').write_bytes(bytes(range(128, 256)) * 4)
    (tmp_path / 'typed.yaml').write_text('rig:\n  ros__parameters:\n    real_time_factor: fast\n')
    return tmp_path


@pytest.mark.parametrize('command', ['rig', 'recorder'])
@pytest.mark.parametrize('args, code, message', [
    (['--params-file', '{dir}/missing.yaml'], 2, '--params-file {dir}/missing.yaml: No such file'),
    (['--params-file', '{dir}/broken.yaml'], 2, 'not valid YAML (line 2)'),
    (['--params-file', '{dir}/scalar.yaml'], 2, 'expected a mapping of node names'),
    (['--params-file', '{dir}/flat.yaml'], 2, "node entry 'rig' must hold a ros__parameters"),
    (['--params-file'], 2, '--params-file needs a file name'),
    (['-p', 'foo'], 2, "invalid ROS arguments: Couldn't parse parameter override rule: '-p foo'"),
    (['-r'], 2, "invalid ROS arguments: Couldn't parse trailing -r flag"),
    (['--params-file', '{dir}/binary.yaml'], 2, 'not a text file (not UTF-8)'),
])
def test_bad_ros_arguments_are_one_line(bad_files, command, args, code, message):
    args = [a.format(dir=bad_files) for a in args]
    done = run(command, *args)
    assert done.returncode == code, done.stderr
    assert done.stderr.startswith(f'{command}: error: ') and message.format(dir=bad_files) in \
        done.stderr, done.stderr
    assert done.stderr.count('\n') == 1 and 'Traceback' not in done.stderr, done.stderr


TOOL_ARGS = {'ramp': ['--to-rpm', '100', '--timeout', '2'], 'fault': ['--timeout', '2', 'show']}


@pytest.mark.parametrize('command', ['ramp', 'fault'])
@pytest.mark.parametrize('args, message', [
    (['--params-file', '{dir}/missing.yaml'], '--params-file {dir}/missing.yaml: No such file'),
    (['--params-file', '{dir}/flat.yaml'], "node entry 'rig' must hold a ros__parameters"),
    (['-p', 'foo'], "invalid ROS arguments: Couldn't parse parameter override rule: '-p foo'"),
])
def test_tools_refuse_bad_ros_arguments_in_one_line(bad_files, command, args, message):
    # The one-shot tools check their ROS arguments as the long-running nodes do (run_tool).
    args = [a.format(dir=bad_files) for a in args]
    done = subprocess.run([script(command), *TOOL_ARGS[command], '--ros-args', *args],
                          env=ros_env(DOMAIN), cwd=REPO, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f'{command}: error: ') and message.format(dir=bad_files) in \
        done.stderr, done.stderr
    assert done.stderr.count('\n') == 1 and 'Traceback' not in done.stderr, done.stderr


# A one-shot tool on run_tool whose body does what argv[1] says; after run_tool it prints
# whether rclpy is still up and exits with run_tool's code.
TOOL = """
import sys, time
import rclpy
from rclpy.node import Node
from dualrotor_ros.nodes.lifecycle import raise_if_stopped, run_tool

class ToolError(RuntimeError):
    pass

def body(node):
    what = sys.argv[1]
    if what == 'fail':
        raise ToolError('the rig\\nsaid no')
    if what == 'spin':
        print('spinning', flush=True)
        while True:
            raise_if_stopped()
            time.sleep(0.01)
    return int(what)

code = run_tool('probe', sys.argv, lambda: Node('probe'), body, errors=(ToolError,),
                on_interrupt=lambda node: print('held', node.get_name(), flush=True))
print('rclpy up after run_tool:', rclpy.ok(), flush=True)
sys.exit(code)
"""


def run_probe(*args, timeout=120):
    return subprocess.run([sys.executable, '-c', TOOL, *args], env=ros_env(DOMAIN), cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('args, code, stderr', [
    (['0'], 0, ''),
    (['3'], 3, ''),                                   # the body's own code passes through
    (['fail'], 1, 'probe: error: the rig said no\n'),  # a listed error: one line
    (['0', '--ros-args', '--params-file'], 2, 'probe: error: --params-file needs a file name\n'),
    (['0', '--ros-args', '-r'], 2,   # rcl's reason goes on after this
     "probe: error: invalid ROS arguments: Couldn't parse trailing -r flag"),
])
def test_run_tool_exit_codes(args, code, stderr):
    done = run_probe(*args)
    assert done.returncode == code, (done.returncode, done.stderr)
    assert done.stderr.startswith(stderr) and done.stderr.count('\n') == (1 if stderr else 0), \
        done.stderr
    assert done.stdout == 'rclpy up after run_tool: False\n', done.stdout


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_run_tool_stops_on_a_signal_with_the_tools_hook(signum):
    proc = subprocess.Popen([sys.executable, '-c', TOOL, 'spin'], env=ros_env(DOMAIN), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == 'spinning\n'
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and err == '', (proc.returncode, err)
    assert out == 'held probe\nrclpy up after run_tool: False\n', out


@pytest.mark.parametrize('args, message', [
    (['-p', 'real_time_factor:=fast'], 'ROS parameters are typed'),
    (['-p', 'real_time_factor:=5'], 'write floats with a decimal point'),
    (['-p', 'bearing_3.clearance:=1.0'], 'bearing_3.clearance'),
    (['-p', 'publish_rate:=3.0'], 'must be a whole number'),
    (['-p', 'scenario:=S9'], 'S9'),
    (['-p', 'pedestal_1.stiffness:=1.0', '-p', 'pedestal_1.cubic_stiffness:=0.0'],
     'static equilibrium lies beyond the divergence limit'),
])
def test_bad_rig_parameters_are_one_line(args, message):
    done = run('rig', *args)
    assert done.returncode == 1, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith('rig: error: ')]
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert 'Traceback' not in done.stderr, done.stderr


@pytest.mark.parametrize('command', ['rig', 'recorder', 'ramp', 'fault'])
def test_ctrl_c_while_importing_is_quiet(command):
    # 0.1 s after the start the script is still importing rclpy/numpy (0.3-2 s); without the
    # launch guard this printed a KeyboardInterrupt traceback from an import. On a fast, warm
    # machine a node may already be up by then (it logs): then it must stop cleanly instead.
    # The child starts with SIGINT blocked, as test_node_shutdown's do: on a loaded host 0.1 s
    # can fall in CPython's own start-up, before any project code, where no script can be
    # quiet; the signal then waits until the guard unblocks it and meets the guard.
    args = {'ramp': ['--to-rpm', '100'], 'fault': ['show']}.get(command, [])
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        proc = subprocess.Popen([script(command), *args], env=ros_env(DOMAIN), cwd=REPO,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err, err
    started = '[INFO]' in out + err
    assert proc.returncode == (0 if started else 130), (proc.returncode, out, err)


def test_the_launch_guard_only_acts_in_a_node_script():
    from dualrotor_ros.nodes import launch_guard
    assert launch_guard.is_node_script('/work/.venv/bin/rig')
    assert launch_guard.is_node_script('dualrotor_ros/nodes/recorder.py')
    assert not launch_guard.is_node_script('/usr/bin/pytest')
    assert signal.getsignal(signal.SIGINT) is not launch_guard.quiet_exit   # not in pytest


def test_rcl_error_text_is_one_line():
    text = lifecycle.rcl_error_text(RuntimeError(
        "failed to initialize rcl: Couldn't parse params file: '--params-file x.yaml'. Error: "
        "Error opening YAML file, at /project/src/parser.c:271, at /project/src/rcl/a.c:415"))
    assert text == ("invalid ROS arguments: Couldn't parse params file: '--params-file x.yaml' "
                    "(Error opening YAML file)")


def test_wait_for_subscribers_holds_the_rig_at_t0():
    rig = RigProcess(WAIT_DOMAIN, 'wait_for_subscribers:=true')
    probe = None
    try:
        deadline = time.monotonic() + 120
        while 'holding at t = 0' not in rig.output():
            assert rig.proc.poll() is None and time.monotonic() < deadline, rig.output()
            time.sleep(0.1)
        time.sleep(2.0)    # a rig that did not hold would be 2 s ahead by now
        probe = Probe(WAIT_DOMAIN)
        probe.keep_only(T.DISPLACEMENT)
        probe.wait_started(rig)
        first = probe.received.get(T.DISPLACEMENT)[0][1]
        assert isinstance(first, PointCloud2) and stamp_ns(first) == 0
        assert 'has a subscriber: starting' in rig.output()
    finally:
        if probe is not None:
            probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log
