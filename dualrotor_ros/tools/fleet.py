"""``dualrotor fleet --rigs N [--fleet FILE.yaml]``: N rigs on one ROS graph, one namespace each.

Clock policy (docs/fleet.md): **the clock follows the namespace.** A rig in namespace NS
publishes its sim clock on ``NS/clock`` (``/clock`` only at the root namespace, as a lone rig
always did), and every tool addressed to NS (``--namespace NS`` or ``--ros-args -r __ns:=NS``)
reads ``NS/clock``. Each rig keeps its own sim time (each may slip on its own when the machine
cannot keep up), so one shared clock could not be right for all of them: a fleet has no
``/clock`` publisher at all, and a third-party ``use_sim_time`` node of rig NS is started with
``-r /clock:=NS/clock``.

``namespaced(argv)`` is the one place that turns ``--namespace NS`` into the ROS arguments
``-r __ns:=NS -r /clock:=NS/clock`` (and adds the clock remap to a plain ``-r __ns:=NS``); the
rig and the tools call it first. No ROS import here: the launcher starts processes.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from dualrotor_ros.contract.units import RAD_S_PER_RPM

FLEET_SCHEMA = 'dualrotor_ros/fleet'
FLEET_VERSION = 1
_NAME = re.compile(r'^(/[A-Za-z_][A-Za-z0-9_]*)+$')
_RIG_KEYS = {'namespace', 'scenario', 'inner_rpm', 'outer_rpm', 'faults', 'parameters',
             'schedule', 'real_time_factor'}
_TOP_KEYS = {'schema', 'version', 'description', 'defaults', 'rigs'}
MAX_RIGS = 64


class FleetError(ValueError):
    """A fleet file, a namespace or a launch that cannot be used (one line)."""


# -- namespaces ------------------------------------------------------------------------------
def check_namespace(ns: object, what: str = '--namespace') -> str:
    if not isinstance(ns, str) or not _NAME.match(ns):
        raise FleetError(f"{what} must be an absolute ROS name such as /rig_2 (letters, digits, "
                         f"_; no trailing /), got {ns!r}")
    return ns


def _ros_section(argv):
    """(index of the first --ros-args or None)."""
    return argv.index('--ros-args') if '--ros-args' in argv else None


def namespaced(argv: Sequence[str]) -> list[str]:
    """argv with ``--namespace NS`` replaced by the ROS remaps of the clock policy.

    ``argv[0]`` is the program. A ``-r __ns:=NS`` already given gets ``-r /clock:=NS/clock``
    added unless /clock is remapped already; ``--namespace`` and a different ``__ns`` together
    are refused. Returns a new list.
    """
    argv = list(argv)
    start = _ros_section(argv)
    plain, ros = (argv, []) if start is None else (argv[:start], argv[start:])
    ns = None
    out = []
    i = 0
    while i < len(plain):
        a = plain[i]
        if a == '--namespace':
            if i + 1 >= len(plain):
                raise FleetError('--namespace needs a value such as /rig_2')
            ns = check_namespace(plain[i + 1])
            i += 2
            continue
        if a.startswith('--namespace='):
            ns = check_namespace(a.partition('=')[2])
            i += 1
            continue
        out.append(a)
        i += 1
    remaps = [ros[j + 1] for j in range(len(ros) - 1) if ros[j] in ('-r', '--remap')]
    given = [r.partition(':=')[2] for r in remaps if r.split(':=')[0].split(':')[-1] == '__ns']
    if ns is not None and given and given[-1].rstrip('/') != ns:
        raise FleetError(f'--namespace {ns} and --ros-args -r __ns:={given[-1]} disagree')
    if ns is None and given:
        ns = given[-1].rstrip('/') or None
    if ns is None:
        return out + ros
    extra = [] if given else ['-r', f'__ns:={ns}']
    if not any(r.split(':=')[0].split(':')[-1] in ('/clock', 'clock') for r in remaps):
        extra += ['-r', f'/clock:={ns}/clock']
    if not ros:
        return out + ['--ros-args'] + extra
    return out + ros + (['--ros-args'] + extra if extra else [])


def namespaced_argv(argv: Sequence[str] | None, prog: str) -> list[str]:
    """namespaced(argv) for a tool's main; a bad namespace is one line and exit code 2."""
    try:
        return namespaced(sys.argv if argv is None else argv)
    except FleetError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        raise SystemExit(2) from None


NAMESPACE_HELP = ("the rig's namespace, e.g. /rig_2: its topics, parameter services and "
                  'NS/clock (the same as --ros-args -r __ns:=/rig_2)')


# -- the fleet file --------------------------------------------------------------------------
def _number(v, where, low=0.0, high=None, open_low=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise FleetError(f'{where}: must be a finite number, got {v!r}')
    if v < low or (open_low and v == low) or (high is not None and v > high):
        raise FleetError(f'{where}: must be in {"(" if open_low else "["}{low:g}, '
                         f'{high if high is not None else "inf"}], got {v!r}')
    return float(v)


def _rig_entry(entry, where, base):
    from dualrotor_ros.model.faults import is_fault_parameter
    from dualrotor_ros.model.parameters import PARAMETER_SPECS, ParameterError, check_value
    if not isinstance(entry, dict):
        raise FleetError(f'{where}: expected a mapping, got {entry!r}')
    for k in entry:
        if k not in _RIG_KEYS:
            raise FleetError(f"{where}.{k}: unknown key; use {', '.join(sorted(_RIG_KEYS))}")
    rig = dict(base) | entry
    out = {'scenario': rig.get('scenario', 'S2'), 'parameters': {}}
    from dualrotor_ros.model import scenario_names
    if out['scenario'] not in scenario_names():
        raise FleetError(f"{where}.scenario: unknown scenario {out['scenario']!r}; known: "
                         f"{', '.join(scenario_names())}")
    for k in ('inner_rpm', 'outer_rpm'):
        if k in rig:
            out['parameters'][f'drive.{k.split("_")[0]}_speed'] = \
                _number(rig[k], f'{where}.{k}', high=19000.0) * RAD_S_PER_RPM
    if 'real_time_factor' in rig:
        out['real_time_factor'] = _number(rig['real_time_factor'], f'{where}.real_time_factor',
                                          high=1000.0)
    for section in ('parameters', 'faults'):
        values = rig.get(section) or {}
        if not isinstance(values, dict):
            raise FleetError(f'{where}.{section}: expected a mapping, got {values!r}')
        for k, v in values.items():
            if section == 'faults' and not is_fault_parameter(k):
                raise FleetError(f"{where}.faults.{k}: not a fault parameter (see `fault "
                                 "--help`)")
            if k not in PARAMETER_SPECS:
                raise FleetError(f"{where}.{section}.{k}: unknown parameter")
            try:
                out['parameters'][k] = check_value(k, v)
            except ParameterError as exc:
                raise FleetError(f'{where}.{section}.{k}: {exc}') from None
    if rig.get('schedule') is not None:
        path = Path(rig['schedule'])
        if not path.is_file():
            raise FleetError(f'{where}.schedule: {path}: no such file')
        from dualrotor_ros.model.faults import ScheduleError, load_schedule
        try:
            load_schedule(path)
        except ScheduleError as exc:
            raise FleetError(f'{where}.schedule: {exc}') from None
        out['schedule'] = str(path)
    return out


def load_fleet(path: str | None = None, rigs: int | None = None) -> list[dict[str, Any]]:
    """[{namespace, scenario, parameters, schedule?, real_time_factor?}] for the fleet."""
    data = {}
    src = ''
    if path is not None:
        from dualrotor_ros.model import ParameterError
        from dualrotor_ros.model.parameters import read_yaml
        try:
            data = read_yaml(path)
        except ParameterError as exc:
            raise FleetError(' '.join(str(exc).split())) from None
        src = f'{path}: '
        for k in data:
            if k not in _TOP_KEYS:
                raise FleetError(f"{src}{k}: unknown key; use {', '.join(sorted(_TOP_KEYS))}")
        if data.get('schema', FLEET_SCHEMA) != FLEET_SCHEMA:
            raise FleetError(f"{src}schema: expected {FLEET_SCHEMA}, got {data['schema']!r}")
        if data.get('version', FLEET_VERSION) != FLEET_VERSION:
            raise FleetError(f"{src}version: {data['version']!r} is not {FLEET_VERSION}")
    entries = data.get('rigs') or []
    if not isinstance(entries, list):
        raise FleetError(f'{src}rigs: expected a list of rigs')
    base = data.get('defaults') or {}
    if not isinstance(base, dict):
        raise FleetError(f'{src}defaults: expected a mapping')
    for k in base:
        if k not in _RIG_KEYS - {'namespace'}:
            raise FleetError(f"{src}defaults.{k}: unknown key")
    n = len(entries) if rigs is None else rigs
    if not 1 <= n <= MAX_RIGS:
        raise FleetError(f'--rigs must be in 1..{MAX_RIGS}, got {n}')
    fleet = []
    for i in range(n):
        entry = entries[i] if i < len(entries) else {}
        where = f'{src}rigs[{i}]'
        rig = _rig_entry(entry, where, base)
        rig['namespace'] = check_namespace(entry.get('namespace', f'/rig_{i + 1}'),
                                           f'{where}.namespace')
        fleet.append(rig)
    names = [r['namespace'] for r in fleet]
    for ns in names:
        if names.count(ns) > 1:
            raise FleetError(f'{src}namespace {ns} is given to two rigs')
    return fleet


# -- the launcher ----------------------------------------------------------------------------
def _value(v):
    return repr(float(v)) if isinstance(v, float) else str(v)


def commands(fleet: Sequence[dict[str, Any]], recorder: str = 'per-rig',
             out_dir: str = 'recordings/fleet', vibration: bool = True,
             python: str | None = None) -> list[tuple[str, list[str]]]:
    """[(name, argv)] of every process of the fleet, rigs first."""
    py = python or sys.executable
    procs = []
    for rig in fleet:
        ns = rig['namespace']
        params = ['-p', f"scenario:={rig['scenario']}",
                  '-p', f"wait_for_subscribers:={'true' if recorder != 'none' else 'false'}"]
        if 'real_time_factor' in rig:
            params += ['-p', f"real_time_factor:={_value(rig['real_time_factor'])}"]
        for k, v in rig['parameters'].items():
            params += ['-p', f'{k}:={_value(v)}']
        procs.append((f'rig{ns}', [py, '-m', 'dualrotor_ros.nodes.rig', '--namespace', ns,
                                   '--ros-args'] + params))
    for rig in fleet:
        ns = rig['namespace']
        if vibration:
            procs.append((f'vibration{ns}', [py, '-m', 'dualrotor_ros.nodes.vibration',
                                             '--ros-args', '-r', f'__ns:={ns}']))
        if recorder == 'per-rig':
            procs.append((f'recorder{ns}', [
                py, '-m', 'dualrotor_ros.nodes.recorder', '--ros-args', '-r', f'__ns:={ns}',
                '-p', f"output_dir:={Path(out_dir) / ns.strip('/').replace('/', '_')}"]))
        if rig.get('schedule'):
            procs.append((f'fault{ns}', [py, '-m', 'dualrotor_ros.nodes.fault', '--namespace',
                                         ns, '--schedule', rig['schedule'], '--timeout', '60']))
    if recorder == 'one':
        from dualrotor_ros.contract import topics as T
        spaces = '|'.join(re.escape(r['namespace']) for r in fleet)
        rel = '|'.join(re.escape(t) for t in T.RECORDED_BY_DEFAULT if not t.startswith('/'))
        procs.append(('recorder', [py, '-m', 'dualrotor_ros.nodes.recorder', '--ros-args',
                                   '-p', f'output_dir:={Path(out_dir) / "all"}',
                                   '-p', f'topics_regex:=^({spaces})/({rel})$']))
    return procs


def run_fleet(procs: Sequence[tuple[str, list[str]]], duration: float | None = None,
              say: Callable[[str], object] = print) -> int:
    """Start every process, wait for Ctrl-C / SIGTERM / duration or a rig's exit, stop all
    (SIGINT, then SIGKILL after 15 s). Returns the exit code."""
    stop = {'now': False}

    def on_signal(*_):
        stop['now'] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    running = []
    code = 0
    try:
        for name, argv in procs:
            # own process group: a terminal's Ctrl-C reaches the fleet, which stops each in turn
            running.append((name, subprocess.Popen(argv, start_new_session=True)))
        say(f'fleet: {len(running)} processes: ' + ', '.join(n for n, _ in running))
        t_end = None if duration is None else time.monotonic() + duration
        while not stop['now'] and (t_end is None or time.monotonic() < t_end):
            for name, p in running:
                if p.poll() is not None and not name.startswith('fault'):
                    say(f'fleet: {name} exited with {p.returncode}: stopping the fleet')
                    code = 1
                    stop['now'] = True
            time.sleep(0.1)
    finally:
        for name, p in reversed(running):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 15
        for name, p in running:
            try:
                p.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for s, h in old.items():
            signal.signal(s, h)
    return code


def _parser():
    from dualrotor_ros.tools.cliargs import (existing_file, int_in_range, positive_float,
                                             writable_dir)
    p = argparse.ArgumentParser(prog='dualrotor fleet', description=__doc__.split('\n')[0])
    p.add_argument('--rigs', type=int_in_range(1, MAX_RIGS),
                   help='number of rigs (default: those of --fleet, else 3)')
    p.add_argument('--fleet', type=existing_file, metavar='FILE.yaml',
                   help='per-rig namespace, scenario, speeds, faults (config/fleet.yaml)')
    p.add_argument('--recorder', choices=('per-rig', 'one', 'none'), default='per-rig',
                   help='a recorder per rig (default), one for all, or none')
    p.add_argument('--out', type=writable_dir, default='recordings/fleet',
                   help='bag directory root (a bag per rig: OUT/rig_1, ...)')
    p.add_argument('--no-vibration', action='store_true', help='no vibration node per rig')
    p.add_argument('--duration', type=positive_float(1e6, unit='s'),
                   help='stop after this many wall seconds (default: Ctrl-C)')
    p.add_argument('--print', action='store_true', help='print the commands, start nothing')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        n = args.rigs if args.rigs is not None else (None if args.fleet else 3)
        fleet = load_fleet(args.fleet, n)
    except FleetError as exc:
        print(f'dualrotor fleet: {exc}', file=sys.stderr)
        return 2
    out = args.out
    if args.recorder != 'none':
        stamp = time.strftime('%Y%m%d_%H%M%S')
        out = os.path.join(args.out, stamp)
    procs = commands(fleet, args.recorder, out, not args.no_vibration)
    if args.print:
        for name, cmd in procs:
            print(f'{name}: ' + ' '.join(cmd))
        return 0
    return run_fleet(procs, args.duration)
