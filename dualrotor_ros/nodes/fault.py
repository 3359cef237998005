"""fault: make the running rig go wrong on command (and right again), on the rig's clock.

    fault set bearing_1.inner_race_defect_depth 5e-6 bearing_1.inner_race_defect_width 0.1
    fault set rotor_inner.eccentricity 80e-6 --at 30        # at rig time 30 s
    fault clear bearing_1                                     # every bearing_1 fault key
    fault clear --all                                         # back to the start-up state
    fault show                                                # state, what is active, changes
    fault --schedule config/faults/spall_bearing1.yaml [--relative]

Everything goes through the rig's standard parameter services (``set_parameters_atomically``,
``get_parameters``), exactly like ``ros2 param set /rig KEY VALUE``: several keys in one ``set``
are applied together or not at all, and a refusal prints the rig's reason in one line (the
model's range, e.g. a defect wider than the ball spacing) while the rig keeps its state.
``clear`` restores the start-up values the rig reports on its latched ``faults`` topic (else the
scenario's defaults). Schedule times are rig (sim) time from /clock; with ``--relative`` they
count from the rig time when the tool starts. Steps already past are applied at once.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import argparse
import math
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import rclpy
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from dualrotor_ros.model import faults as F
from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract.units import S_PER_NS
from dualrotor_ros.tools.fleet import NAMESPACE_HELP, namespaced_argv
from dualrotor_ros.nodes.lifecycle import EXIT_OK, raise_if_stopped, run_tool, usage_error
from dualrotor_ros.nodes.node_help import plain_arguments

if TYPE_CHECKING:
    from rclpy.client import Client

    from dualrotor_ros.model.parameters import ModelParameters


# How long an accepted request may wait for the rig's answer: a running rig answers at its next
# block; the margin is for a host that starves it.
ANSWER_TIMEOUT_S = 180.0


class FaultToolError(RuntimeError):
    """A one-line reason the command could not do what was asked."""


def parse_pairs(words: Sequence[str]) -> dict[str, str]:
    """['k1', 'v1', 'k2', 'v2'] -> {k: text}; a usage error for an odd count or repeats."""
    if not words or len(words) % 2:
        raise FaultToolError('set expects KEY VALUE pairs, e.g. '
                             'fault set bearing_1.inner_race_defect_depth 5e-6')
    out = {}
    for key, value in zip(words[::2], words[1::2]):
        if key in out:
            raise FaultToolError(f"'{key}' given twice")
        out[key] = value
    return out


def check_pairs(pairs: Mapping[str, str]) -> None:
    """Refuse, before any rig is looked for, a value the model's own range check refuses
    (NaN, out of range, not a number) and a dotted name that is no model parameter. Checks
    across parameters (a defect wider than the ball spacing) and read-only parameters stay
    with the rig, which knows its current set."""
    from dualrotor_ros.model.parameters import PARAMETER_SPECS, ParameterError, check_value
    for key, text in pairs.items():
        if key in PARAMETER_SPECS:
            try:
                value = float(text)
            except ValueError:
                value = text                 # check_value names the key and the unit
            try:
                check_value(key, value)
            except ParameterError as exc:
                raise FaultToolError(str(exc)) from None   # one line when printed
        elif '.' in key:
            raise FaultToolError(f"unknown parameter '{key}': not a model parameter (see "
                                 "'fault show' or 'ros2 param list /rig')")


def typed_value(name: str, text: str, ptype: int) -> int | float | bool:
    """The text as the rig parameter's own type (ROS parameters are typed)."""
    if ptype == ParameterType.PARAMETER_INTEGER:
        try:
            return int(text)
        except ValueError:
            raise FaultToolError(f"'{name}' is an integer parameter; '{text}' is not an "
                                 'integer') from None
    if ptype == ParameterType.PARAMETER_DOUBLE:
        try:
            return float(text)   # nan and inf pass here: the rig refuses them with its reason
        except ValueError:
            raise FaultToolError(f"'{name}' takes a number in SI units; '{text}' is not "
                                 'one') from None
    if ptype == ParameterType.PARAMETER_BOOL:
        if text.lower() in ('true', 'false'):
            return text.lower() == 'true'
        raise FaultToolError(f"'{name}' is a boolean parameter: true or false")
    raise FaultToolError(f"'{name}' is not a numeric parameter of the rig")


def expand_keys(keys: Iterable[str]) -> list[str]:
    """Fault parameter names from full names or group prefixes (bearing_1, rub_inner, sensors)."""
    out = []
    for key in keys:
        if key in F.FAULT_PARAMETERS:
            out.append(key)
            continue
        group = [k for k in F.FAULT_PARAMETERS if k.startswith(key.rstrip('.') + '.')]
        if not group:
            raise FaultToolError(f"'{key}' is neither a fault parameter nor a group of them "
                                 '(bearing_N, rub_inner, rub_outer, rub_shafts, pedestal_N, '
                                 'sensors, rotor_inner, rotor_outer)')
        out += group
    return list(dict.fromkeys(out))


def _param_value(pv):
    return {ParameterType.PARAMETER_DOUBLE: pv.double_value,
            ParameterType.PARAMETER_INTEGER: pv.integer_value,
            ParameterType.PARAMETER_BOOL: pv.bool_value,
            ParameterType.PARAMETER_STRING: pv.string_value}.get(pv.type)


class FaultTool(Node):
    """Client of the rig's parameter services, /clock and ``faults`` topic."""

    def __init__(self, rig_name):
        super().__init__('fault')
        self.rig = rig_name if rig_name.startswith('/') else \
            self.get_namespace().rstrip('/') + '/' + rig_name
        self.get_client = self.create_client(GetParameters, f'{self.rig}/get_parameters')
        self.set_client = self.create_client(SetParametersAtomically,
                                             f'{self.rig}/set_parameters_atomically')
        self.clock_s = None
        self.faults_text = None
        self.create_subscription(Clock, T.CLOCK, self.on_clock, 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(String, T.FAULTS, self.on_faults, latched)

    def on_clock(self, msg: Clock) -> None:
        self.clock_s = msg.clock.sec + msg.clock.nanosec * S_PER_NS

    def on_faults(self, msg: String) -> None:
        self.faults_text = msg.data

    # -- plumbing -----------------------------------------------------------------------------
    def spin_until(self, predicate: Callable[[], object], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            raise_if_stopped()
            rclpy.spin_once(self, timeout_sec=0.05)
        return True

    def call(self, client: Client, request: Any, timeout: float,
             answer_timeout: float | None = None) -> Any:
        if not self.spin_until(client.service_is_ready, timeout):
            raise FaultToolError(f'no rig node {self.rig} answering on {client.srv_name} '
                                 f'within {timeout:g} s (is the rig running, same '
                                 'ROS_DOMAIN_ID?)')
        future = client.call_async(request)
        wait = timeout if answer_timeout is None else max(timeout, answer_timeout)
        if not self.spin_until(future.done, wait):
            raise FaultToolError(f'{client.srv_name} did not answer within {wait:g} s; the '
                                 "change may still take effect: check with 'fault show'")
        return future.result()

    def get(self, names: Iterable[str], timeout: float) -> dict[str, tuple[int, Any]]:
        """{name: (type, value)} of rig parameters; PARAMETER_NOT_SET for unknown ones."""
        names = list(names)
        res = self.call(self.get_client, GetParameters.Request(names=names), timeout)
        if len(res.values) == len(names):
            return {n: (pv.type, _param_value(pv)) for n, pv in zip(names, res.values)}
        if len(names) == 1:   # rclpy answers nothing at all for an undeclared name
            return {names[0]: (ParameterType.PARAMETER_NOT_SET, None)}
        out = {}
        for n in names:
            out.update(self.get([n], timeout))
        return out

    def set(self, values: Mapping[str, Any], timeout: float) -> None:
        """Set {name: typed value} atomically; FaultToolError with the rig's reason if refused."""
        request = SetParametersAtomically.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        result = self.call(self.set_client, request, timeout, ANSWER_TIMEOUT_S).result
        if not result.successful:
            raise FaultToolError(f'the rig refused {", ".join(values)}: '
                                 f'{result.reason or "no reason given"} (nothing changed)')

    def typed(self, pairs: Mapping[str, Any], timeout: float) -> dict[str, Any]:
        """Text values -> the rig's parameter types; unknown names refused before any change."""
        current = self.get(list(pairs), timeout)
        unknown = [k for k, (t, _) in current.items() if t == ParameterType.PARAMETER_NOT_SET]
        if unknown:
            raise FaultToolError(f"the rig has no parameter {', '.join(map(repr, unknown))}; "
                                 "see 'ros2 param list /rig' or 'fault show'")
        return {k: typed_value(k, v, current[k][0]) if isinstance(v, str) else v
                for k, v in pairs.items()}

    def wait_clock(self, timeout: float) -> float:
        if not self.spin_until(lambda: self.clock_s is not None, timeout):
            raise FaultToolError(f'no /clock from the rig within {timeout:g} s; schedules and '
                                 '--at run on the rig clock (rig parameter publish_clock)')
        return self.clock_s

    def initial_state(self, timeout: float) -> dict[str, Any]:
        """Start-up values of the fault parameters: the faults topic, else scenario defaults."""
        self.spin_until(lambda: self.faults_text is not None, min(timeout, 2.0))
        if self.faults_text is not None:
            try:
                return F.parse_fault_text(self.faults_text)['initial']
            except (ValueError, KeyError):
                pass
        scenario = self.get(['scenario'], timeout)['scenario'][1] or 'S2'
        from dualrotor_ros.model import load_parameters   # only for this fallback
        base = load_parameters(scenario)
        return {k: base[k] for k in F.available_fault_parameters()}

    # -- commands -----------------------------------------------------------------------------
    def cmd_set(self, pairs: Mapping[str, Any], at_s: float | None, timeout: float) -> None:
        values = self.typed(pairs, timeout)
        if at_s is not None:
            self.wait_until(at_s, timeout)
        else:
            self.spin_until(lambda: self.clock_s is not None, 1.0)   # to report the rig time
        self.set(values, timeout)
        when = f' at rig time {self.clock_s:.3f} s' if self.clock_s is not None else ''
        print('set ' + ', '.join(f'{k} = {v!r}' for k, v in values.items()) + when)

    def cmd_clear(self, keys: Iterable[str], clear_all: bool, timeout: float) -> None:
        initial = self.initial_state(timeout)
        names = list(initial) if clear_all else expand_keys(keys)
        current = self.get(names, timeout)
        restore = {k: initial[k] for k in names if k in initial
                   and current[k][0] != ParameterType.PARAMETER_NOT_SET
                   and current[k][1] != initial[k]}
        if not restore:
            print('nothing to clear: ' + ('every fault parameter has' if clear_all else
                                          ', '.join(names) + ' at') + ' its start-up value')
            return
        typed = {k: (int(v) if current[k][0] == ParameterType.PARAMETER_INTEGER else float(v))
                 for k, v in restore.items()}
        self.set(typed, timeout)
        print('cleared ' + ', '.join(f'{k} = {v!r}' for k, v in typed.items()))

    def cmd_show(self, timeout: float) -> None:
        names = list(F.FAULT_PARAMETERS)
        values = {k: v for k, (t, v) in self.get(names, timeout).items()
                  if t != ParameterType.PARAMETER_NOT_SET}
        self.spin_until(lambda: self.faults_text is not None and self.clock_s is not None, 1.0)
        truth = None
        if self.faults_text is not None:
            try:
                truth = F.parse_fault_text(self.faults_text)
            except ValueError:
                truth = None
        initial = truth['initial'] if truth else {}
        clock = f'{self.clock_s:.3f} s' if self.clock_s is not None else 'unknown'
        print(f'rig {self.rig}, rig time {clock}')
        active = F.active_faults(values)
        healthy = 'none (healthy machine, ideal instruments)'
        print('active: ' + ('; '.join(active) if active else healthy))
        for k in names:
            if k in values:
                mark = ' *' if k in initial and values[k] != initial[k] else ''
                print(f'  {k} = {values[k]!r}{mark}')
        if truth is None:
            print('(no ground truth on the faults topic: changes are not listed)')
            return
        print(f"changes ({len(truth['changes'])}, * = differs from start-up):")
        for c in truth['changes']:
            print(f"  t = {c['time_s']:.6f} s  {c['parameter']}: {c['previous']!r} -> "
                  f"{c['new']!r}")

    def wait_until(self, t_s: float, timeout: float) -> None:
        """Spin until the rig clock reaches t_s (sim time); refuses if the clock stalls."""
        last, stalled_since = None, time.monotonic()
        self.wait_clock(timeout)
        while self.clock_s < t_s:
            raise_if_stopped()
            rclpy.spin_once(self, timeout_sec=0.02)
            if self.clock_s != last:
                last, stalled_since = self.clock_s, time.monotonic()
            elif time.monotonic() - stalled_since > max(timeout, ANSWER_TIMEOUT_S):
                raise FaultToolError(f'the rig clock stood still at {self.clock_s:.3f} s for '
                                     f'{max(timeout, ANSWER_TIMEOUT_S):g} s (paused?) before '
                                     f'{t_s:g} s')

    def rig_parameters(self, timeout: float) -> ModelParameters:
        """The rig's model parameter set as it is now (for checking a whole schedule)."""
        from dualrotor_ros.model import PARAMETER_SPECS, ModelParameters, ParameterError
        names = list(PARAMETER_SPECS)
        got = self.get(names, timeout)
        missing = [k for k, (t, _) in got.items() if t == ParameterType.PARAMETER_NOT_SET]
        if missing:
            raise FaultToolError(f'the rig does not have the model parameters '
                                 f"{', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}"
                                 ' (an older rig?)')
        try:
            return ModelParameters({k: v for k, (_, v) in got.items()})
        except ParameterError as exc:
            raise FaultToolError(f'the rig reports an inconsistent parameter set: {exc}') from None

    def cmd_schedule(self, path: str, relative: bool, timeout: float) -> None:
        # The whole schedule is checked against the rig's parameters first: a step the model
        # refuses must not leave the rig with half a schedule applied.
        try:
            schedule = F.load_schedule(path, params=self.rig_parameters(timeout))
        except F.ScheduleError as exc:
            raise FaultToolError(str(exc)) from None
        now = self.wait_clock(timeout)
        offset = now if relative else 0.0
        steps = [(t + offset, ch) for t, ch in schedule.steps]
        past = [s for s in steps if s[0] <= now]
        future = [s for s in steps if s[0] > now]
        if past:
            merged = {}
            for _, ch in past:
                merged.update(ch)
            print(f'{len(past)} step(s) at or before rig time {now:.3f} s: applied at once')
            future.insert(0, (now, merged))
        for i, (t, changes) in enumerate(future):
            self.wait_until(t, timeout)
            values = self.typed(changes, timeout)
            self.set(values, timeout)
            print(f'rig time {self.clock_s:9.3f} s (step at {t:.3f} s): '
                  + ', '.join(f'{k} = {v:.6g}' for k, v in values.items()), flush=True)
        print(f'schedule {schedule.source} done ({len(steps)} step(s))')


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='fault', description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog='\n\n'.join(__doc__.split('\n\n')[1:]))
    p.add_argument('--schedule', metavar='FILE',
                   help='YAML fault schedule to run on the rig clock (config/faults/*.yaml)')
    p.add_argument('--relative', action='store_true',
                   help='schedule times count from the rig time when the tool starts')
    p.add_argument('--node', default='rig', help='rig node name (default rig, in --namespace)')
    p.add_argument('--namespace', metavar='NS', help=NAMESPACE_HELP)
    p.add_argument('--timeout', type=float, default=10.0,
                   help='wait for the rig services and clock, s (default 10; the answer to a '
                        f'set may take up to {ANSWER_TIMEOUT_S:g} s when the rig loads its fault '
                        'kernel)')
    sub = p.add_subparsers(dest='command')
    s = sub.add_parser('set', help='set fault parameters: KEY VALUE [KEY VALUE ...] [--at T]',
                       description='KEY VALUE pairs (SI units; negative values such as -5e-6 '
                                   'are values, not options); --at T: at rig (sim) time T s')
    # REMAINDER: argparse would take '-5e-6' for an option; --at is picked out by split_at.
    s.add_argument('pairs', nargs=argparse.REMAINDER, metavar='KEY VALUE')
    c = sub.add_parser('clear', help='back to the start-up values: KEY|GROUP ... or --all')
    c.add_argument('keys', nargs='*', metavar='KEY')
    c.add_argument('--all', action='store_true', help='every fault parameter')
    sub.add_parser('show', help='the fault state, what is active and the recorded changes')
    return p


def split_at(words: Sequence[str]) -> tuple[list[str], float | None]:
    """(pairs, at) from the words after 'set': '--at T' / '--at=T' anywhere among them."""
    rest, at, i = [], None, 0
    while i < len(words):
        w = words[i]
        if w == '--at' or w.startswith('--at='):
            if w.startswith('--at='):
                text = w[5:]
            else:
                text = words[i + 1] if i + 1 < len(words) else ''
            try:
                at = float(text)
            except ValueError:
                raise FaultToolError(f"--at expects a rig time in s, got '{text}'") from None
            i += 1 if w.startswith('--at=') else 2
            continue
        rest.append(w)
        i += 1
    return rest, at


def _check_args(a):
    if a.schedule and a.command:
        raise FaultToolError('give either --schedule FILE or a command (set, clear, show)')
    if not a.schedule and not a.command:
        raise FaultToolError('give a command (set, clear, show) or --schedule FILE')
    if not (math.isfinite(a.timeout) and a.timeout > 0):
        raise FaultToolError('--timeout must be a positive number of seconds')
    if a.command == 'set' and a.at is not None and not (math.isfinite(a.at) and a.at >= 0):
        raise FaultToolError('--at must be a rig time >= 0 s')
    if a.command == 'clear' and not a.keys and not a.all:
        raise FaultToolError('clear what? give KEY/GROUP names or --all')
    if a.command == 'clear' and a.keys and a.all:
        raise FaultToolError('give KEY/GROUP names or --all, not both')


def main(args: Sequence[str] | None = None) -> int:
    argv = namespaced_argv(args, 'fault')
    parser = build_parser()
    a = parser.parse_args(plain_arguments(argv))   # rclpy's would raise on bad ones
    schedule = None
    try:
        if a.command == 'set':
            words, a.at = split_at(a.pairs)
        _check_args(a)
        pairs = parse_pairs(words) if a.command == 'set' else None
        if pairs is not None:
            check_pairs(pairs)
        if a.command == 'clear' and a.keys:
            expand_keys(a.keys)
        if a.schedule:
            schedule = F.load_schedule(a.schedule)   # file errors before any ROS start-up
    except (FaultToolError, F.ScheduleError) as exc:
        return usage_error('fault', exc)

    def command(node: FaultTool) -> int:
        try:
            if schedule is not None:
                node.cmd_schedule(a.schedule, a.relative, a.timeout)
            elif a.command == 'set':
                node.cmd_set(pairs, a.at, a.timeout)
            elif a.command == 'clear':
                node.cmd_clear(a.keys, a.all, a.timeout)
            else:
                node.cmd_show(a.timeout)
        except BrokenPipeError:   # `fault show | head`
            sys.stdout = None
        return EXIT_OK

    return run_tool('fault', argv, lambda: FaultTool(a.node), command, errors=(FaultToolError,))


if __name__ == '__main__':
    sys.exit(main())
