"""The private and internal APIs the project relies on, wrapped in one place with a version check.

- `mcap_ros2._dynamic` (CDR encoders/decoders built from schema text): the bag layer.
- rclpy's `subscription.handle.take_message` (take messages outside an executor): the
  recorder's drain and the nodes' intakes.
- rclpy's `RCLError` (what `rclpy.init` raises on bad ROS arguments), public only through
  `rclpy.impl.implementation_singleton`: the life cycle.
- foxglove-sdk's "outbox for client ADDR full" log record (0.30 has no public drop count): the
  Foxglove server's slow-client diagnostics.

No other module may import an underscore-private module or name of rclpy, mcap, mcap_ros2 or
foxglove (tests/package/test_compat_private_api.py greps for it).

Each wrapper checks, once, that the installed distribution is a tested version and that the
private attribute is there. If not, it raises CompatError naming the package, the installed and
the tested versions, so an upgrade fails here with one message instead of deep in a callback.
Set DUALROTOR_COMPAT_UNCHECKED=1 to skip the version comparison (the attributes are still
checked) when trying a newer release.

rclpy is imported only inside the rclpy wrappers: the bag layer stays importable without ROS.
"""
from __future__ import annotations

import functools
import importlib.metadata
import logging
import os
import re
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rclpy.subscription import Subscription

# Distribution name(s) -> version prefixes tested with the code here.
TESTED = {
    'mcap-ros2-support': ('0.5.', '0.6.'),
    'rclpy': ('7.1.',),   # Jazzy
    'foxglove-sdk': ('0.30.',),
}
# rclpy comes as the `ros-rclpy` wheel from PyPI, as `rclpy` from a ROS install.
DISTRIBUTIONS = {
    'mcap-ros2-support': ('mcap-ros2-support',),
    'rclpy': ('ros-rclpy', 'rclpy'),
    'foxglove-sdk': ('foxglove-sdk',),
}
UNCHECKED_ENV = 'DUALROTOR_COMPAT_UNCHECKED'


class CompatError(RuntimeError):
    """An installed package is not a version this project was tested with, or lacks the
    private attribute the project uses."""


def installed_version(package: str) -> str | None:
    """Installed version of `package` (a key of TESTED), or None if no metadata is found."""
    for dist in DISTRIBUTIONS[package]:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def _tested_text(package):
    return ' or '.join(p + 'x' for p in TESTED[package])


@functools.lru_cache(maxsize=None)
def check_version(package: str) -> str | None:
    """Raise CompatError unless the installed `package` is a tested version. Cached."""
    version = installed_version(package)
    if os.environ.get(UNCHECKED_ENV) == '1':
        return version
    if version is None:
        # No distribution metadata (e.g. a source tree on PYTHONPATH): the attribute checks of
        # the wrappers are all that can be done.
        return None
    if not version.startswith(TESTED[package]):
        raise CompatError(
            f'{package} {version} is installed; dualrotor_ros uses its private API and was tested '
            f'with {_tested_text(package)} (dualrotor_ros/compat.py). Install a tested version '
            f'or set {UNCHECKED_ENV}=1 to try this one.')
    return version


def _missing(package, what):
    return CompatError(
        f'{package} {installed_version(package) or "(unknown version)"} has no {what}, which '
        f'dualrotor_ros uses (tested with {_tested_text(package)}; dualrotor_ros/compat.py)')


# -- mcap_ros2 ------------------------------------------------------------------------------------
def _mcap_dynamic():
    check_version('mcap-ros2-support')
    try:
        from mcap_ros2 import _dynamic
    except ImportError as exc:
        raise _missing('mcap-ros2-support', f'mcap_ros2._dynamic ({exc})') from None
    for name in ('serialize_dynamic', 'generate_dynamic'):
        if not callable(getattr(_dynamic, name, None)):
            raise _missing('mcap-ros2-support', f'mcap_ros2._dynamic.{name}')
    return _dynamic


def cdr_encoders(schema_name: str, schema_text: str) -> dict[str, Callable[[Any], bytes]]:
    """{type name: encoder(dict) -> CDR bytes} for a ros2msg schema (serialize_dynamic)."""
    return _mcap_dynamic().serialize_dynamic(schema_name, schema_text)


def cdr_decoders(schema_name: str, schema_text: str) -> dict[str, Callable[[bytes], Any]]:
    """{type name: decoder(CDR bytes) -> message} for a ros2msg schema (generate_dynamic)."""
    return _mcap_dynamic().generate_dynamic(schema_name, schema_text)


# -- rclpy ----------------------------------------------------------------------------------------
def _check_rclpy():
    check_version('rclpy')


def take_serialized(subscription: Subscription) -> tuple[Any, dict[str, int]] | None:
    """Take one message from a raw subscription outside an executor: (CDR bytes, info dict with
    'source_timestamp'/'received_timestamp' ns) or None when nothing is queued."""
    for taken in drain_serialized(subscription, limit=1):
        return taken
    return None


def drain_serialized(subscription: Subscription, limit: int | None = None,
                     raw: bool = True) -> Iterator[tuple[Any, dict[str, int]]]:
    """Yield (message, info) for every message queued on a subscription (at most `limit`),
    holding the subscription's handle while taking, as rclpy's executor does. raw=True: the
    message is its CDR bytes; raw=False: a message object of the subscription's type."""
    _check_rclpy()
    handle = subscription.handle
    take = getattr(handle, 'take_message', None)
    if take is None:
        raise _missing('rclpy', 'Subscription.handle.take_message')
    taken_count = 0
    with handle:
        while limit is None or taken_count < limit:
            taken = take(subscription.msg_type, raw)
            if taken is None:
                return
            taken_count += 1
            yield taken


@functools.lru_cache(maxsize=None)
def rcl_error() -> type[Exception]:
    """rclpy's RCLError class (raised by rclpy.init on arguments rcl refuses)."""
    _check_rclpy()
    from rclpy.impl.implementation_singleton import rclpy_implementation
    error = getattr(rclpy_implementation, 'RCLError', None)
    if not (isinstance(error, type) and issubclass(error, Exception)):
        raise _missing('rclpy', 'rclpy.impl.implementation_singleton.rclpy_implementation.RCLError')
    return error


# -- foxglove-sdk ---------------------------------------------------------------------------------
# The SDK logs (through Python logging, at most once per 30 s process-wide) when it drops a
# client's oldest message; this logger name and text are its internals.
FOXGLOVE_DROP_LOGGER = 'foxglove.websocket.connected_client.send_lossy'
_OUTBOX_FULL = re.compile(r'outbox for client (\S+) full')


class FoxgloveDropCounter(logging.Handler):
    """Counts foxglove-sdk's outbox-full reports per client address (`reports`)."""

    def __init__(self):
        super().__init__(level=logging.INFO)
        self.reports = {}

    def emit(self, record: logging.LogRecord) -> None:
        match = _OUTBOX_FULL.search(record.getMessage())
        if match:
            self.reports[match.group(1)] = self.reports.get(match.group(1), 0) + 1


def watch_foxglove_drops() -> FoxgloveDropCounter:
    """A FoxgloveDropCounter attached to the SDK's drop logger; undo with unwatch_foxglove_drops.
    Call before foxglove.start_server; it sets the SDK's log level to INFO."""
    check_version('foxglove-sdk')
    import foxglove
    if not callable(getattr(foxglove, 'set_log_level', None)):
        raise _missing('foxglove-sdk', 'foxglove.set_log_level')
    counter = FoxgloveDropCounter()
    sdk_log = logging.getLogger(FOXGLOVE_DROP_LOGGER)
    sdk_log.setLevel(logging.INFO)
    sdk_log.addHandler(counter)
    foxglove.set_log_level(logging.INFO)
    return counter


def unwatch_foxglove_drops(counter: FoxgloveDropCounter) -> None:
    logging.getLogger(FOXGLOVE_DROP_LOGGER).removeHandler(counter)
