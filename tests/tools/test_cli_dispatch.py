"""The `dualrotor` dispatcher: one line for an unknown command and for any exception a
subcommand raises (domain errors by their message, others with their type), Ctrl-C exit 130,
DUALROTOR_DEBUG=1 gives the traceback back; importing it loads no ROS, numba or matplotlib."""
import os
import subprocess
import sys
import types

import pytest

from dualrotor_ros.tools import cli
from dualrotor_ros.model.parameters import ParameterError

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture
def raising(monkeypatch):
    """A subcommand `boom` whose main raises the exception given to the returned setter."""
    module = types.ModuleType('dualrotor_fake_boom')
    sys.modules[module.__name__] = module
    monkeypatch.setitem(cli.SUBCOMMANDS, 'boom', (module.__name__, 'raises'))
    monkeypatch.delenv('DUALROTOR_DEBUG', raising=False)

    def set_exception(exc):
        def main(argv):
            raise exc
        module.main = main
    yield set_exception
    del sys.modules[module.__name__]


@pytest.mark.parametrize('exc, line', [
    (ZeroDivisionError('float division by zero'),
     'dualrotor boom: error: ZeroDivisionError: float division by zero'),
    (ParameterError("'simulation.dt' must be finite,\n got nan"),
     "dualrotor boom: error: 'simulation.dt' must be finite, got nan"),
    (FileNotFoundError(2, 'No such file or directory', '/no/such'),
     'dualrotor boom: error: /no/such: No such file or directory'),
    (PermissionError(13, 'Permission denied', '/root/x'),
     'dualrotor boom: error: /root/x: Permission denied'),
    (RuntimeError(), 'dualrotor boom: error: RuntimeError'),
])
def test_exception_is_one_line(raising, capsys, exc, line):
    raising(exc)
    assert cli.main(['boom']) == 1
    err = capsys.readouterr().err
    assert err.splitlines() == [line]


def test_keyboard_interrupt_exits_130_quietly(raising, capsys):
    raising(KeyboardInterrupt())
    assert cli.main(['boom']) == 130
    assert capsys.readouterr().err == ''


def test_debug_lets_the_traceback_through(raising, monkeypatch):
    raising(ZeroDivisionError('x'))
    monkeypatch.setenv('DUALROTOR_DEBUG', '1')
    with pytest.raises(ZeroDivisionError):
        cli.main(['boom'])


def test_usage_errors_pass_through(raising, capsys):
    raising(SystemExit(2))     # argparse's own one-line error and exit code
    with pytest.raises(SystemExit):
        cli.main(['boom'])


def test_unknown_command_is_one_line_and_help_is_the_list(capsys):
    assert cli.main(['fly']) == 2
    out, err = capsys.readouterr()
    assert out == '' and len(err.splitlines()) == 1 and "'fly'" in err and 'simulate' in err
    assert cli.main(['--help']) == 0
    out, err = capsys.readouterr()
    assert err == '' and all(name in out for name in cli.SUBCOMMANDS)


def test_import_is_light():
    code = ('import sys, dualrotor_ros.tools.cli; '
            'print(sorted({m.split(".")[0] for m in sys.modules} & {"rclpy", "numba", '
            '"matplotlib"}))')
    done = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, check=True)
    assert done.stdout.strip() == '[]'
