"""One life cycle for every node: `run_node` for the long-running ones (rig, recorder, replay,
vibration, monitor, foxglove_server), `run_tool` for the one-shot tools (ramp, fault).

    sys.exit(run_node('rig', Rig, args, errors=(ParameterError,)))
    return run_tool('ramp', argv, make_ramp, run_ramp, errors=(RigError,),
                    on_interrupt=Ramp.hold_here)

`run_node(name, node_factory, args=None, *, errors=(), on_start=None)` -> process exit code:

1. The ROS arguments are checked before rclpy sees them: every `--params-file` must exist, be
   readable and hold a YAML mapping of node names to `ros__parameters` mappings; any other
   argument rclpy refuses (`-p foo`, a trailing `-r`) gives one line, not an RCLError traceback
   (rcl's own error log line is swallowed). Exit code 2.
2. rclpy starts without its signal handlers. SIGINT/SIGTERM only set a stop event, so nothing
   is interrupted in the middle of a callback, of building the node (a recorder's half-open
   bag) or of the shutdown; a node built after a signal goes straight to step 5.
3. `node_factory()` builds the node. An exception of a type in `errors` (or a parameter of the
   wrong type/value, which rclpy raises while declaring) is one line `NAME: error: ...`, exit 1.
4. An executor (single-threaded) serves the node's callbacks on a side thread, in a blocking
   wait that a guard condition ends at stop (no polling). If the node has `run(stop)`, the
   main thread calls it (the recorder's drain loop) and the process ends when it returns;
   otherwise the main thread waits for the stop event. `on_start(node, stop)`, if given, runs
   on the main thread first (the rig starts its stepping thread there).
5. At stop: the node's timers are cancelled and the executor thread ends (its callback in
   progress finishes), then `node.close()` if the node has one (errors in `errors` are one
   line, exit 1), then the executor and the node are destroyed, rclpy shut down. So no timer
   or intake drain runs while close() destroys what it uses.

`run_tool(name, argv, node_factory, body, *, errors=(), on_interrupt=None)` -> exit code, for a
tool that does one job on the main thread and ends (its own spin loops, no executor):

1. `install_tool_signals()`: SIGINT/SIGTERM only set `TOOL_STOP`, and the tool's spin loops call
   `raise_if_stopped()`, so the KeyboardInterrupt comes out of the tool's own code, never from
   inside rclpy or a `finally` that is cleaning up.
2. The ROS arguments are checked and rclpy started as in run_node (one line, exit 2).
3. `node_factory()` builds the node, `body(node)` does the job and returns the exit code. An
   exception of a type in `errors` is one line `NAME: error: ...`, exit 1. A stop request
   (or ExternalShutdownException) is exit 130, after `on_interrupt(node)` (ramp holds the rotor
   where it is).
4. The node is destroyed and rclpy shut down, whatever happened.

Usage errors a tool finds before any ROS start-up (its own options, a file it reads) go through
`usage_error(name, exc)`: the same one line, exit 2.

`name_native_thread()` gives the calling thread its Python name at the OS level too, so
`top -H`, py-spy and the rig's benchmark can tell the executor, stepping and publishing threads
apart (Python 3.11 names only its own thread objects).
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Sequence
from types import FrameType
from typing import TYPE_CHECKING, TypeVar

from dualrotor_ros.tools.cliargs import YamlFileError, load_yaml_file

if TYPE_CHECKING:
    from rclpy.executors import Executor
    from rclpy.node import Node

NodeT = TypeVar('NodeT', bound='Node')

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


_PR_SET_NAME = 15   # linux/prctl.h
_LIBC = None
TOOL_STOP = threading.Event()        # a one-shot tool was asked to stop


def install_tool_signals() -> None:
    """SIGINT/SIGTERM set TOOL_STOP (run_tool; see the module docstring)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: TOOL_STOP.set())


def raise_if_stopped() -> None:
    """KeyboardInterrupt here, at a point the tool chose, once a signal came."""
    if TOOL_STOP.is_set():
        raise KeyboardInterrupt


def name_native_thread() -> None:
    """The calling thread's OS name := its Python name (15 bytes at most); Linux only, and a
    no-op where prctl is missing."""
    global _LIBC
    if not sys.platform.startswith('linux'):
        return
    try:
        if _LIBC is None:
            _LIBC = ctypes.CDLL(None)   # the process's own symbols: libc's prctl
        _LIBC.prctl(_PR_SET_NAME, threading.current_thread().name.encode()[:15], 0, 0, 0)
    except (OSError, AttributeError):
        pass


class ArgumentError(ValueError):
    """A ROS command-line argument that cannot be used (one line)."""


def ros_arguments(args: Sequence[str]) -> list[str]:
    """The arguments inside --ros-args ... [--] sections of args."""
    out, inside = [], False
    for arg in args:
        if arg == '--ros-args':
            inside = True
        elif arg == '--' and inside:
            inside = False
        elif inside:
            out.append(arg)
    return out


def check_params_file(path: str) -> None:
    """Raise ArgumentError unless path is a readable YAML params file in the ROS 2 layout."""
    try:
        content = load_yaml_file(path, '--params-file')
    except YamlFileError as exc:
        raise ArgumentError(str(exc)) from None
    if not isinstance(content, dict) or not content:
        raise ArgumentError(f'--params-file {path}: expected a mapping of node names to '
                            f'{{ros__parameters: {{...}}}}, got {type(content).__name__}')
    for node, section in content.items():
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
            raise ArgumentError(f'--params-file {path}: node entry {node!r} must hold a '
                                f'ros__parameters mapping')


def check_ros_arguments(args: Sequence[str]) -> None:
    """Check what rclpy would only report as an RCLError: the params files."""
    inner = ros_arguments(args)
    for i, arg in enumerate(inner):
        if arg == '--params-file':
            if i + 1 >= len(inner) or inner[i + 1].startswith('-'):
                raise ArgumentError('--params-file needs a file name')
            check_params_file(inner[i + 1])


def rcl_error_text(exc: BaseException) -> str:
    """rcl's multi-line 'failed to initialize rcl: X. Error: Y, at file:line' -> one line."""
    text = ' '.join(str(exc).split())
    text = text.replace('failed to initialize rcl: ', '')
    head, _, detail = text.partition('. Error: ')
    head, detail = head.split(', at ')[0], detail.split(', at ')[0]
    return f'invalid ROS arguments: {head}' + (f' ({detail})' if detail else '')


def init_rclpy(args: Sequence[str]) -> None:
    """rclpy.init without signal handlers; rcl's own error line on stderr is kept back and
    only shown again if the init succeeds (it then belongs to something else)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from dualrotor_ros import compat
    rcl_error = compat.rcl_error()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            failed = None
        except rcl_error as exc:
            failed = exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        if failed is not None:
            raise ArgumentError(rcl_error_text(failed)) from None
        captured.seek(0)
        text = captured.read()
        if text:
            os.write(2, text)


class Lifecycle:
    """Signal handling and the executor thread of one node (used by run_node)."""

    def __init__(self):
        self.stop = threading.Event()
        self.node = None
        self.wake = None
        self.previous = {}

    def install_signals(self) -> None:
        for signum in (signal.SIGINT, signal.SIGTERM):
            self.previous[signum] = signal.signal(signum, self.on_signal)

    def restore_signals(self) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)

    def on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.request_stop()

    def request_stop(self) -> None:
        self.stop.set()
        if self.wake is not None:
            self.wake.trigger()

    def serve(self, executor: Executor) -> None:
        """Side thread: the node's callbacks, blocking in rcl_wait until work or the wake-up."""
        name_native_thread()
        while not self.stop.is_set():
            executor.spin_once()


def print_error(name: str, exc: object) -> None:
    """`NAME: error: ...` on stderr, on one line (YAML parser messages span several)."""
    print(f'{name}: error: ' + ' '.join(str(exc).split()), file=sys.stderr)


def usage_error(name: str, exc: object) -> int:
    """A usage error found before any ROS start-up: one line, the usage exit code."""
    print_error(name, exc)
    return EXIT_USAGE


def start_rclpy(argv: Sequence[str]) -> None:
    """The ROS arguments checked, then rclpy started; ArgumentError if either refuses."""
    check_ros_arguments(argv)
    init_rclpy(argv)


def run_node(name: str, node_factory: Callable[[], Node], args: Sequence[str] | None = None, *,
             errors: tuple[type[BaseException], ...] = (),
             on_start: Callable[[Node, threading.Event], object] | None = None) -> int:
    """Run a node from start to a clean shutdown; returns the process exit code."""
    import rclpy
    from rclpy.exceptions import (InvalidParameterTypeException,
                                  InvalidParameterValueException)
    from rclpy.executors import SingleThreadedExecutor
    argv = list(sys.argv if args is None else args)
    try:
        start_rclpy(argv)
    except ArgumentError as exc:
        print_error(name, exc)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    life = Lifecycle()
    life.install_signals()
    node = executor = server = None
    code = EXIT_OK
    try:
        try:
            node = node_factory()
        except InvalidParameterTypeException as exc:
            print_error(name, f'{exc}; ROS parameters are typed: write floats with a decimal '
                              f'point (5.0, not 5)')
            return EXIT_ERROR
        except (InvalidParameterValueException,) + tuple(errors) as exc:
            print_error(name, exc)
            return EXIT_ERROR
        except KeyboardInterrupt:
            return EXIT_INTERRUPTED
        life.node = node
        if life.stop.is_set():
            return code   # stopped while starting: straight to the shutdown below
        life.wake = node.create_guard_condition(lambda: None)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        server = threading.Thread(target=life.serve, args=(executor,), name=f'{name}-executor',
                                  daemon=True)
        server.start()
        if on_start is not None and not life.stop.is_set():
            on_start(node, life.stop)
        if hasattr(node, 'run'):
            node.run(life.stop)
        else:
            while not life.stop.wait(3600.0):   # a signal interrupts the wait
                pass
    except tuple(errors) as exc:
        print_error(name, exc)
        code = EXIT_ERROR
    finally:
        life.node = node if node is not None else object()
        life.request_stop()
        if node is not None:
            for timer in list(node.timers):
                timer.cancel()
        if server is not None:
            server.join(timeout=5.0)
        if node is not None and hasattr(node, 'close'):
            try:
                node.close()
            except tuple(errors) as exc:
                print_error(name, exc)
                code = EXIT_ERROR
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        life.restore_signals()
    return code


def run_tool(name: str, argv: Sequence[str], node_factory: Callable[[], NodeT],
             body: Callable[[NodeT], int], *, errors: tuple[type[BaseException], ...] = (),
             on_interrupt: Callable[[NodeT], object] | None = None) -> int:
    """Run a one-shot tool from its ROS start-up to a clean shutdown (see the module
    docstring); returns the process exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    install_tool_signals()
    node = None
    try:
        start_rclpy(argv)
        node = node_factory()
        raise_if_stopped()   # a signal while starting: no job begun
        return body(node)
    except ArgumentError as exc:
        print_error(name, exc)
        return EXIT_USAGE
    except tuple(errors) as exc:
        print_error(name, exc)
        return EXIT_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        if node is not None and on_interrupt is not None:
            on_interrupt(node)
        return EXIT_INTERRUPTED
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
