"""``dualrotor simulate``: run the model without ROS, as fast as the core allows, into a bag.

Writes the topics, types and messages of a live recording (the rig node and this tool share
``streams.py``: the same serialised bytes), so every analysis tool works on both. Header stamps
are sim time from 0, as on the live rig with its sim clock; log times are the start's wall-clock
time plus the sim time at which a live rig would have published the message.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Sequence

from tqdm import tqdm

from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract.units import S_PER_NS
from dualrotor_ros.bag.errors import BagError
from dualrotor_ros.bag.qos import qos_dict
from dualrotor_ros.bag.writer import BagWriter
from dualrotor_ros.model.faults import FaultLog, ScheduleError, load_schedule
from dualrotor_ros.model import (ParameterError, SimulationDiverged, Simulator, load_parameters,
                                 scenario_names)
from dualrotor_ros.model.parameters import ModelParameters, StepSizeWarning
from dualrotor_ros.model.simulator import Block
from dualrotor_ros.model.statics import StaticSolveError
from dualrotor_ros.contract.streams import (StreamBuilder, StreamConfigError, positive_rate,
                                            rig_info_text, string_message)

RELIABLE = [qos_dict(reliability='reliable', durability='volatile')]
LATCHED = [qos_dict(reliability='reliable', durability='transient_local')]


def one_line(exc: object) -> str:
    """An error's text on one line (YAML parser messages span several)."""
    return ' '.join(str(exc).split())


def parse_overrides(pairs: Iterable[str] | None) -> dict[str, float]:
    out = {}
    for item in pairs or ():
        key, sep, value = item.partition('=')
        if not sep:
            raise ParameterError(f"--set expects key=value, got '{item}'")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"--set {key}: '{value}' is not a number") from None
    return out


class OfflineRecording:
    """Feeds Simulator blocks through the rig's streams into a BagWriter."""

    def __init__(self, writer, sim, builder, epoch_ns, namespace='/', schedule=None):
        self.writer = writer
        self.sim = sim
        self.builder = builder
        self.epoch_ns = epoch_ns
        self.schedule = schedule
        self.fault_log = FaultLog(sim.params, sim.params.scenario)
        self.scheduled_until_s = 0.0
        ns = namespace.rstrip('/')
        self.name = {t: (t if t.startswith('/') else f'{ns}/{t}') for t in T.TYPES}
        for topic in (T.DISPLACEMENT, T.ACCELERATION, T.DISPLACEMENT_PREVIEW, T.KEYPHASOR['inner'],
                      T.KEYPHASOR['outer'], T.JOINT_STATES, T.RIG_INFO, T.FAULTS):
            writer.add_topic(self.name[topic], T.TYPES[topic],
                             LATCHED if topic in (T.RIG_INFO, T.FAULTS) else RELIABLE)
        self.counts = {}

    def _write_latched(self, topic, text, ns):
        log_ns = self.epoch_ns + ns
        self.writer.write(self.name[topic], string_message(text), log_ns, log_ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def write_info(self, ns: int = 0) -> None:
        """rig_info and the faults ground truth, as the rig publishes them at start-up."""
        self._write_latched(T.RIG_INFO, rig_info_text(self.sim, self.builder), ns)
        self._write_latched(T.FAULTS, self.fault_log.text(), ns)

    def apply_schedule(self) -> None:
        """Before the next block: every scheduled change due by its start, in effect from it
        (as on the live rig: a change takes effect at the next block), logged with that time.
        A step between two block starts is applied at the second one."""
        if self.schedule is None:
            return
        t0_ns = self.sim.sample_index * self.builder.sample_period_ns
        until_s = (t0_ns + self.builder.sample_period_ns / 2) * S_PER_NS
        due = self.schedule.due(self.scheduled_until_s, until_s)
        self.scheduled_until_s = until_s
        if not due:
            return
        changes = {}
        for _, step in due:
            changes.update(step)
        self.sim.update_parameters(changes)
        self.fault_log.record(changes, t0_ns * S_PER_NS)
        self._write_latched(T.RIG_INFO, rig_info_text(self.sim, self.builder), t0_ns)
        self._write_latched(T.FAULTS, self.fault_log.text(), t0_ns)

    def write_block(self, block: Block) -> int:
        """The rig's messages for a block, logged when a live rig would publish them: the
        displacement block once computed (its end), the others at their stamps."""
        messages = self.builder.messages(block, clock=False)
        messages.sort(key=lambda item: item[1])   # stable: publishing order within a stamp
        for topic, ns, data in messages:
            log_ns = self.epoch_ns + ns
            self.writer.write(self.name[topic], data, log_ns, log_ns)
            self.counts[topic] = self.counts.get(topic, 0) + 1
        return (block.first_sample + block.n) * self.builder.sample_period_ns


MAX_DURATION_S = 1e6      # 11.6 days of sim time: far beyond any study, and the block count fits


def build_model(scenario: str, overrides: dict[str, float] | None,
                warn: Callable[[str], object] = print) -> tuple[ModelParameters, Simulator]:
    """Parameters and Simulator for a scenario with overrides; a step-size warning goes to
    ``warn`` as one line (not a Python warning on stderr). Raises ParameterError or
    StaticSolveError."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', StepSizeWarning)
        params = load_parameters(scenario, overrides)
        sim = Simulator(params)
    for item in caught:
        if issubclass(item.category, StepSizeWarning):
            warn(f'warning: {one_line(item.message)}')
        else:
            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    return params, sim


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='dualrotor simulate', description=__doc__.split('\n')[0])
    ap.add_argument('--scenario', default='S2', help='scenario overlay (default S2)')
    ap.add_argument('--duration', type=float, default=10.0,
                    help=f'simulated time, s (at most {MAX_DURATION_S:g})')
    ap.add_argument('--out', required=True, help='bag directory to create')
    ap.add_argument('--set', action='append', metavar='KEY=VALUE',
                    help='override a model parameter (SI units), e.g. bearing_3.clearance=3e-6')
    ap.add_argument('--publish-rate', type=float, default=50.0, help='blocks per second')
    ap.add_argument('--preview-rate', type=float, default=200.0, help='preview rate, Hz')
    ap.add_argument('--faults', metavar='FILE',
                    help='YAML fault schedule (times in sim s): each step takes effect at the '
                         'first block starting at or after its time')
    ap.add_argument('--compression', default='zstd', choices=('zstd', 'lz4', 'none'))
    ap.add_argument('--quiet', action='store_true', help='no progress bar')
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.scenario not in scenario_names():
            raise ParameterError(f"unknown scenario '{args.scenario}'; known: "
                                 f"{', '.join(scenario_names())}")
        if not (math.isfinite(args.duration) and 0 < args.duration <= MAX_DURATION_S):
            raise ParameterError(f'--duration must be a positive number of seconds, at most '
                                 f'{MAX_DURATION_S:g}, got {args.duration}')
        for option, value in (('--publish-rate', args.publish_rate),
                              ('--preview-rate', args.preview_rate)):
            try:
                positive_rate(value, option)
            except StreamConfigError as exc:
                raise ParameterError(f'{exc} (per second)') from None
        params, sim = build_model(args.scenario, parse_overrides(args.set),
                                  warn=lambda text: print(f'dualrotor simulate: {text}',
                                                          file=sys.stderr))
        try:
            builder = StreamBuilder(sim.probe_names, params['simulation.sample_rate'],
                                    args.publish_rate, args.preview_rate,
                                    sim.accelerometer_names)
        except StreamConfigError as exc:
            raise StreamConfigError(f'--publish-rate {args.publish_rate:g} / --preview-rate '
                                    f'{args.preview_rate:g}: {exc}') from None
        if builder.block_samples > sim.max_block_samples:
            sim = Simulator(params, max_block_samples=builder.block_samples)
        schedule = (load_schedule(args.faults, params) if args.faults is not None else None)
    except (ParameterError, StreamConfigError, ScheduleError, StaticSolveError) as exc:
        print(f'dualrotor simulate: {one_line(exc)}', file=sys.stderr)
        return 2
    n_blocks = int(math.ceil(args.duration * args.publish_rate - 1e-9))
    wall0 = time.perf_counter()
    try:
        writer = BagWriter(args.out, compression=args.compression,
                           custom_data={'generator': 'dualrotor simulate',
                                        'scenario': args.scenario})
    except BagError as exc:
        print(f'dualrotor simulate: {exc}', file=sys.stderr)
        return 2
    status = 0
    with writer:
        rec = OfflineRecording(writer, sim, builder, epoch_ns=time.time_ns(),
                               schedule=schedule)
        rec.write_info()
        try:
            for _ in tqdm(range(n_blocks), desc='simulating', unit='block', disable=args.quiet,
                          file=sys.stderr):
                rec.apply_schedule()
                rec.write_block(sim.advance(builder.block_samples))
        except SimulationDiverged as exc:
            print(f'dualrotor simulate: {exc}; the bag holds everything before it',
                  file=sys.stderr)
            status = 1
    wall = time.perf_counter() - wall0
    print(f'wrote {args.out}: {sim.time:.3f} s of scenario {args.scenario} in {wall:.1f} s '
          f'({sim.time / wall:.1f}x real time); messages: '
          + ', '.join(f'{t} {n}' for t, n in rec.counts.items()))
    return status
