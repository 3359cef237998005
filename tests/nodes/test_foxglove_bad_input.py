"""Bad settings for foxglove_server and vibration: a one-line error naming the setting, no
traceback (no rig needed). Both run on the shared node life cycle (nodes/lifecycle.py), as the
rig does: a bad setting exits 1, a bad ROS argument or params file 2; --help starts nothing."""
import socket
import subprocess

import pytest

from support.bagtools import REPO, ros_env, script

DOMAIN = 114


def run(command, *params):
    args = [script(command), '--ros-args'] + [a for p in params for a in ('-p', p)]
    return subprocess.run(args, env=ros_env(DOMAIN), cwd=REPO, capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize('param, named', [
    ('port:=70000', 'port'), ('port:=-1', 'port'), ('port:=abc', 'port'),
    ('address:=nowhere.invalid', 'nowhere.invalid'), ('message_backlog_size:=0',
                                                      'message_backlog_size'),
    ('drain_interval_s:=nan', 'drain_interval_s'), ('topics:=["bad name!"]', 'topics'),
])
def test_foxglove_server_refuses_bad_settings(param, named):
    done = run('foxglove_server', param)
    assert done.returncode == 1, done.stderr
    errors = [line for line in done.stderr.splitlines() if 'error' in line.lower()]
    assert len(errors) == 1 and named in errors[0], done.stderr
    assert 'Traceback' not in done.stderr


def test_foxglove_server_port_in_use():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        done = run('foxglove_server', f'port:={s.getsockname()[1]}')
    assert done.returncode == 1 and 'Address already in use' in done.stderr, done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.parametrize('param', ['window_s:=-1.0', 'window_s:=nan', 'period_s:=0.0',
                                   'orbit_span_s:=1e9', 'window_s:=1'])
def test_vibration_refuses_bad_settings(param):
    done = run('vibration', param)
    assert done.returncode == 1, done.stderr
    assert 'vibration: error:' in done.stderr and param.split(':=')[0] in done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.parametrize('command', ['foxglove_server', 'vibration'])
def test_help_prints_and_starts_no_node(command):
    # A bad params file after --help proves nothing was parsed or started.
    done = subprocess.run([script(command), '--help', '--ros-args', '--params-file',
                           '/nonexistent/params.yaml'], env=ros_env(DOMAIN), cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f'{command}:') and 'Traceback' not in done.stderr
    assert done.stderr == ''


@pytest.mark.parametrize('command', ['foxglove_server', 'vibration'])
@pytest.mark.parametrize('content, reason', [
    (None, 'No such file'), ('rig:\n  ros__parameters: {a: [1.0, \n  - :: ]]\n', 'not valid YAML'),
    ('- 1\n- two\n', 'expected a mapping')])
def test_bad_params_file_is_one_line(command, content, reason, tmp_path):
    path = tmp_path / 'params.yaml'
    if content is not None:
        path.write_text(content)
    done = subprocess.run([script(command), '--ros-args', '--params-file', str(path)],
                          env=ros_env(DOMAIN), cwd=REPO, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and reason in lines[0], done.stderr
