"""A quiet Ctrl-C while a node console script is still importing (rclpy, numpy, the model: the
longest part of its start-up): exit code 130 and no KeyboardInterrupt traceback.

Imported first by each node module (before rclpy). The handler only goes in when the process
is that console script (so importing a node module in a test changes nothing) and stays until
something installs its own: lifecycle.py's run_node, or run_tool for ramp and fault.
Nothing is open yet while it can fire, so leaving at once loses nothing.

Before this runs, CPython's own start-up (site, the editable install's finder) turns
a SIGINT into a traceback that no project code can catch. A launcher that must be quiet from
the first instant starts the script with SIGINT and SIGTERM blocked: they stay pending, and this
module unblocks them once its handler is in (a pending SIGINT then exits quietly, a SIGTERM
ends the process by its default action). It uses the C module `_signal`: importing `signal`
(its enums) is slow enough to leave a window unguarded.
"""
import _signal as signal    # allowed by name in tests/package/test_compat_private_api.py
import os
import sys

NODE_SCRIPTS = frozenset(('rig', 'recorder', 'replay', 'ramp', 'monitor', 'fault',
                          'foxglove_server', 'vibration'))
EXIT_INTERRUPTED = 130


def quiet_exit(signum: int, frame: object) -> None:
    """The handler: leave at once with EXIT_INTERRUPTED (nothing is open yet)."""
    os._exit(EXIT_INTERRUPTED)


def is_node_script(argv0: str | None) -> bool:
    name = os.path.basename(argv0 or '')
    return os.path.splitext(name)[0] in NODE_SCRIPTS


def install() -> bool:
    """Install the quiet handler when running as a node script; True if it was installed.
    Then unblock SIGINT/SIGTERM if the launcher blocked them (they are delivered now)."""
    if not is_node_script(sys.argv[0] if sys.argv else ''):
        return False
    installed = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if installed:   # else someone chose a handler already (e.g. SIG_IGN from a launcher)
        signal.signal(signal.SIGINT, quiet_exit)
    if hasattr(signal, 'pthread_sigmask'):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    return installed


install()
