"""A recording as arrays: probe samples, keyphasor instants, speeds and the rig description.

Reads a bag through the project's log reader (``dualrotor_ros.bag.reader``), never through ROS.
Times are in s relative to the recording origin (the first displacement sample of the bag), so
they stay exact to the ns even when the stamps are wall-clock epochs.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence

from dataclasses import dataclass, field, replace

import numpy as np
import yaml

from dualrotor_ros.contract import topics as T
from .errors import AnalysisError
from dualrotor_ros.contract.units import (MS_PER_S, NS_PER_S, RPM_PER_HZ, RPM_PER_RAD_S,
                                          S_PER_NS)


@dataclass
class Recording:
    """Contiguous probe samples plus everything timed against them (SI units throughout).

    samples: probe name -> (n,) displacement in m; sample k is at ``t_start + k / fs``.
    keyphasors: rotor ('inner'/'outer') -> once-per-turn instants in s (whole recording).
    speeds: rotor -> (t s, omega rad/s) from joint_states (may be empty).
    acceleration: accelerometer name -> (m,) acceleration in m/s^2 from the optional
    ``acceleration`` topic; sample k is at ``acceleration_t_start + k / acceleration_fs``
    (empty when not recorded). It covers the displacement window where it was recorded.
    faults: [(t s, dict)] of the optional latched ``faults`` topic (YAML ground truth), in
    time order, t mapped from the log time onto the stamps' timebase (whole recording).
    """

    samples: dict
    fs: float
    t_start: float = 0.0
    keyphasors: dict = field(default_factory=dict)
    speeds: dict = field(default_factory=dict)
    rig_info: dict = field(default_factory=dict)
    t0_ns: int = 0
    source: str = ''
    gaps: list = field(default_factory=list)
    acceleration: dict = field(default_factory=dict)
    acceleration_fs: float = 0.0
    acceleration_t_start: float = 0.0
    acceleration_gaps: list = field(default_factory=list)
    faults: list = field(default_factory=list)

    # -- basic geometry of the record ---------------------------------------------------------
    @property
    def n(self) -> int:
        return len(next(iter(self.samples.values()))) if self.samples else 0

    @property
    def duration(self) -> float:
        return self.n / self.fs

    @property
    def t_end(self) -> float:
        return self.t_start + self.duration

    @property
    def probe_names(self) -> list[str]:
        return list(self.samples)

    @property
    def accelerometer_names(self) -> list[str]:
        return list(self.acceleration)

    def acceleration_time(self) -> np.ndarray:
        m = len(next(iter(self.acceleration.values()))) if self.acceleration else 0
        return self.acceleration_t_start + np.arange(m) / (self.acceleration_fs or 1.0)

    def accelerometer(self, name: str) -> np.ndarray:
        try:
            return self.acceleration[name]
        except KeyError:
            raise AnalysisError(
                f"no accelerometer '{name}' in {self.source or 'the recording'}; "
                f"accelerometers present: {', '.join(self.acceleration) or 'none'} (topic "
                f"'{T.ACCELERATION}', {T.TYPES[T.ACCELERATION]})") from None

    def time(self) -> np.ndarray:
        return self.t_start + np.arange(self.n) / self.fs

    def probe(self, name: str) -> np.ndarray:
        try:
            return self.samples[name]
        except KeyError:
            raise AnalysisError(
                f"no probe '{name}' in {self.source or 'the recording'}; "
                f"probes present: {', '.join(self.samples) or 'none'}") from None

    def probe_info(self, name: str) -> dict:
        """The rig_info entry of a probe ({name, body, angle_rad, ...}), or {} if not described."""
        for p in self.rig_info.get('probes', []) or []:
            if isinstance(p, dict) and p.get('name') == name:
                return p
        return {}

    def xy_pair(self, name: str) -> tuple[str, str]:
        """Probe pair for an orbit: 'inner_disk' or 'inner_disk_x' -> ('inner_disk_x', '..._y')."""
        base = name[:-2] if name.endswith(('_x', '_y')) else name
        x, y = base + '_x', base + '_y'
        missing = [p for p in (x, y) if p not in self.samples]
        if missing:
            raise AnalysisError(
                f"an orbit of '{base}' needs the X/Y pair {x}, {y}; missing: {', '.join(missing)}; "
                f"probes present: {', '.join(self.samples)}")
        return x, y

    def require_duration(self, seconds: float, why: str) -> None:
        if self.duration + 0.5 / self.fs < seconds:
            raise AnalysisError(
                f'{why} needs at least {seconds:.4g} s of contiguous data; the selected window '
                f'holds {self.duration:.4g} s ({self.n} samples at {self.fs:g} Hz). '
                'Record longer, widen --start/--end, or ask for a coarser resolution.')

    # -- rotors ---------------------------------------------------------------------------------
    def keyphasor(self, rotor: str = 'inner', minimum: int = 2,
                  why: str = 'this analysis') -> np.ndarray:
        """Keyphasor instants of ``rotor`` inside the sample window (s)."""
        if rotor not in T.ROTORS:
            raise AnalysisError(f"unknown rotor '{rotor}'; choose one of {', '.join(T.ROTORS)}")
        kp = np.asarray(self.keyphasors.get(rotor, ()), dtype=float)
        kp = kp[(kp >= self.t_start) & (kp <= self.t_end - 1.0 / self.fs)]
        if len(kp) < minimum:
            topic = T.KEYPHASOR[rotor]
            have = len(self.keyphasors.get(rotor, ()))
            raise AnalysisError(
                f"{why} needs at least {minimum} once-per-turn keyphasor instants of the {rotor} "
                f"rotor (topic '{topic}', sensor_msgs/TimeReference) inside the window "
                f"{self.t_start:.4g}-{self.t_end:.4g} s; found {len(kp)} there "
                f"({have} in the whole recording). Record '{topic}' or widen the window.")
        return kp

    def speed_rpm(self, rotor: str = 'inner') -> tuple[np.ndarray, np.ndarray]:
        """(t s, speed r/min) per revolution from the keyphasor, else from joint_states."""
        kp = np.asarray(self.keyphasors.get(rotor, ()), dtype=float)
        if len(kp) >= 2:
            return 0.5 * (kp[1:] + kp[:-1]), RPM_PER_HZ / np.diff(kp)
        t, w = self.speeds.get(rotor, (np.empty(0), np.empty(0)))
        if len(t) == 0:
            raise AnalysisError(
                f"no speed for the {rotor} rotor: needs '{T.KEYPHASOR[rotor]}' or "
                f"'{T.JOINT_STATES}' in the recording")
        return np.asarray(t), np.asarray(w) * RPM_PER_RAD_S

    def speed_rpm_at(self, t: float | np.ndarray, rotor: str = 'inner') -> np.ndarray:
        ts, rpm = self.speed_rpm(rotor)
        return np.interp(t, ts, rpm)

    # -- windows --------------------------------------------------------------------------------
    def window(self, start: float | None = None, end: float | None = None) -> Recording:
        """Sub-recording over [start, end) s (recording time); None keeps that end."""
        start = self.t_start if start is None else float(start)
        end = self.t_end if end is None else float(end)
        if end <= start:
            raise AnalysisError(f'empty window: --end {end:g} s is not after --start {start:g} s')
        i0 = int(np.ceil((start - self.t_start) * self.fs - 1e-6))
        i1 = int(np.floor((end - self.t_start) * self.fs + 1e-6))
        i0, i1 = max(i0, 0), min(i1, self.n)
        if i1 - i0 < 2:
            raise AnalysisError(
                f'the window {start:g}-{end:g} s holds no data; the recording covers '
                f'{self.t_start:.4g}-{self.t_end:.4g} s')
        accel, accel_start = _cut_series(self.acceleration, self.acceleration_fs,
                                         self.acceleration_t_start, start, end)
        return replace(self, samples={k: v[i0:i1] for k, v in self.samples.items()},
                       t_start=self.t_start + i0 / self.fs, acceleration=accel,
                       acceleration_t_start=accel_start)

    def select(self, probes: Iterable[str]) -> Recording:
        """Only these probes (unknown names raise with the list of those present)."""
        return replace(self, samples={p: self.probe(p) for p in probes})


def _cut_series(series, fs, t_start, start, end):
    """(series cut to [start, end) s, its new start time); unchanged if empty."""
    if not series or not fs:
        return series, t_start
    n = len(next(iter(series.values())))
    i0 = max(int(np.ceil((start - t_start) * fs - 1e-6)), 0)
    i1 = min(max(int(np.floor((end - t_start) * fs + 1e-6)), i0), n)
    return {k: v[i0:i1] for k, v in series.items()}, t_start + i0 / fs


# ------------------------------------------------------------------------------------------------
# Building a Recording from decoded messages


def _stamp_ns(msg):
    return T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def _block_columns(msg, want, topic=T.DISPLACEMENT, what='probe'):
    """(names, (width, n_want) float64) of one PointCloud2 block, checking its layout."""
    names = tuple(f.name for f in msg.fields)
    for i, f in enumerate(msg.fields):
        if int(f.datatype) != T.POINTFIELD_FLOAT64 or int(f.offset) != 8 * i:
            raise AnalysisError(
                f"{topic} field '{f.name}' is not a FLOAT64 at offset {8 * i} "
                f'(datatype {f.datatype}, offset {f.offset}); the topic contract '
                f'(dualrotor_ros/contract/topics.py) needs one little-endian FLOAT64 per {what}')
    if getattr(msg, 'is_bigendian', False):
        raise AnalysisError(f'{topic} blocks are big-endian; the topic contract needs '
                            'little-endian FLOAT64 fields')
    width = int(msg.width) * max(int(getattr(msg, 'height', 1)), 1)
    block = T.PointCloudLayout(names).unpack(bytes(msg.data), width)
    idx = [names.index(p) for p in want]
    return names, block[:, idx]


def _spans(stamps_ns, widths, fs):
    """Split blocks into contiguous spans; returns (list of (i_first, i_last)), gaps list."""
    tol_ns = 0.5 * NS_PER_S / fs + 2
    spans, gaps, first = [], [], 0
    for i in range(len(stamps_ns) - 1):
        expected = stamps_ns[i] + widths[i] * NS_PER_S / fs
        jump = stamps_ns[i + 1] - expected
        if abs(jump) > tol_ns:
            spans.append((first, i))
            gaps.append((expected, jump))
            first = i + 1
    spans.append((first, len(stamps_ns) - 1))
    return spans, gaps


def recording_from_messages(messages: Iterable[tuple[str, int, object]],
                            probes: Sequence[str] | None = None, start: float | None = None,
                            end: float | None = None, source: str = '',
                            topic_names: Mapping[str, str] | None = None) -> Recording:
    """Build a Recording from ``(topic, log_time_ns, msg)`` tuples (the reader's ``decoded()``).

    topic_names maps the contract's relative names (topics.DISPLACEMENT, ...) to the names
    actually in the log (for namespaced recordings); default: the relative names themselves.
    start/end are s from the first displacement sample; the window must lie in one contiguous
    span of blocks.
    """
    names = {rel: rel for rel in CONTRACT_TOPICS}
    names.update(topic_names or {})
    by_name = {v: k for k, v in names.items()}
    blocks, kp_ns, js, rig_info = [], {r: [] for r in T.ROTORS}, {}, {}
    accel_blocks, accel_names, fault_msgs, block_log = [], None, [], []
    field_names, want = None, None
    kp_topic = {T.KEYPHASOR[r]: r for r in T.ROTORS}
    for topic, log_ns, msg in messages:
        rel = by_name.get(topic, by_name.get(topic.lstrip('/'), None))
        if rel == T.ACCELERATION:
            names_i = tuple(f.name for f in msg.fields)
            accel_names = accel_names or names_i
            if names_i != accel_names:
                raise AnalysisError(f'acceleration fields changed mid-recording: '
                                    f'{accel_names} -> {names_i}')
            _, cols = _block_columns(msg, accel_names, T.ACCELERATION, 'accelerometer')
            accel_blocks.append((_stamp_ns(msg), cols))
        elif rel == T.FAULTS:
            fault_msgs.append((log_ns, _fault_dict(msg.data, log_ns)))
        elif rel == T.DISPLACEMENT:
            block_log.append((log_ns, _stamp_ns(msg), int(msg.width) * max(int(msg.height), 1)))
            if field_names is None:
                field_names = tuple(f.name for f in msg.fields)
                want = list(field_names) if probes is None else list(probes)
                missing = [p for p in want if p not in field_names]
                if missing:
                    raise AnalysisError(
                        f"probe(s) {', '.join(missing)} not in the recording; probes present: "
                        f"{', '.join(field_names)}")
            names_i, cols = _block_columns(msg, want)
            if names_i != field_names:
                raise AnalysisError(f'displacement fields changed mid-recording: '
                                    f'{field_names} -> {names_i}')
            blocks.append((_stamp_ns(msg), cols))
        elif rel in kp_topic:
            kp_ns[kp_topic[rel]].append(_stamp_ns(msg))
        elif rel == T.JOINT_STATES:
            t_ns = _stamp_ns(msg)
            for j, name in enumerate(msg.name):
                if j < len(msg.velocity):
                    js.setdefault(name, []).append((t_ns, float(msg.velocity[j])))
        elif rel == T.RIG_INFO:
            try:
                rig_info = yaml.safe_load(msg.data) or {}
            except yaml.YAMLError as exc:
                raise AnalysisError(f"rig_info is not valid YAML: {exc}".replace('\n', ' ')) \
                    from None
    if not blocks:
        raise AnalysisError(
            f"no '{names[T.DISPLACEMENT]}' messages (sensor_msgs/msg/PointCloud2 probe blocks) in "
            f"{source or 'the recording'}; every analysis needs them. Record the rig's default "
            'topic set (topics.RECORDED_BY_DEFAULT).')
    blocks.sort(key=lambda b: b[0])
    stamps = np.array([b[0] for b in blocks], dtype=np.int64)
    widths = np.array([len(b[1]) for b in blocks])
    fs = _sample_rate(rig_info, stamps, widths)
    t0_ns = int(stamps[0])
    spans, gaps = _spans(stamps, widths, fs)
    span_times = [((stamps[a] - t0_ns) * S_PER_NS, (stamps[b] - t0_ns) * S_PER_NS + widths[b] / fs)
                  for a, b in spans]
    lo = span_times[0][0] if start is None else float(start)
    hi = span_times[-1][1] if end is None else float(end)
    chosen = [k for k, (a, b) in enumerate(span_times) if a - 0.5 / fs <= lo and hi <= b + 0.5 / fs]
    if not chosen:
        gap_txt = '; '.join(f'{(g - t0_ns) * S_PER_NS:.6g} s: {j * S_PER_NS * MS_PER_S:+.4g} ms'
                            for g, j in gaps)
        span_txt = ', '.join(f'{a:.6g}-{b:.6g} s' for a, b in span_times)
        raise AnalysisError(
            f'the displacement blocks are not contiguous over {lo:.6g}-{hi:.6g} s '
            f'({len(gaps)} gap(s)/overlap(s) at {gap_txt}); spectra and vectors need evenly '
            f'spaced samples. Choose --start/--end inside one contiguous span: {span_txt}')
    a, b = spans[chosen[0]]
    data = np.concatenate([blk[1] for blk in blocks[a:b + 1]], axis=0)
    rec = Recording(
        samples={p: np.ascontiguousarray(data[:, i]) for i, p in enumerate(want)},
        fs=fs, t_start=(stamps[a] - t0_ns) * S_PER_NS,
        keyphasors={r: (np.array(sorted(v), dtype=np.int64) - t0_ns) * S_PER_NS
                    for r, v in kp_ns.items()},
        speeds={r: _speed_series(js.get(j, []), t0_ns)
                for r, j in zip(T.ROTORS, T.ROTOR_JOINTS)},
        rig_info=rig_info, t0_ns=t0_ns, source=source,
        gaps=[((g - t0_ns) * S_PER_NS, j * S_PER_NS) for g, j in gaps],
        faults=_fault_times(fault_msgs, block_log, fs, t0_ns))
    if accel_blocks:
        _attach_acceleration(rec, accel_blocks, accel_names, t0_ns)
    if start is not None or end is not None:
        rec = rec.window(start, end)
    return rec


CONTRACT_TOPICS = (T.DISPLACEMENT, T.JOINT_STATES, T.RIG_INFO, *T.KEYPHASOR.values(),
                   T.ACCELERATION, T.FAULTS)


def _fault_dict(text, log_ns):
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise AnalysisError(f"a '{T.FAULTS}' message (logged at {log_ns} ns) is not valid YAML: "
                            f'{exc}'.replace('\n', ' ')) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise AnalysisError(f"a '{T.FAULTS}' message (logged at {log_ns} ns) is not a YAML "
                            f'mapping but {type(data).__name__}')
    return data


def _fault_times(fault_msgs, block_log, fs, t0_ns):
    """[(t s, dict)]: a std_msgs/String has no stamp, so its log time is mapped onto the stamps'
    timebase through the displacement block logged nearest to it: a block goes out when its
    last sample is computed, so (log time - stamp of its end) is the log clock's offset there.
    This follows a sim clock that slips as well as a wall-clock log time."""
    if not fault_msgs:
        return []
    block_log = sorted(block_log)
    logs = np.array([b[0] for b in block_log], dtype=np.int64)
    offsets = np.array([b[0] - b[1] - int(round(b[2] * NS_PER_S / fs)) for b in block_log],
                       dtype=np.int64)
    out = []
    for log_ns, data in sorted(fault_msgs, key=lambda m: m[0]):
        k = int(np.clip(np.searchsorted(logs, log_ns), 1, len(logs) - 1)) if len(logs) > 1 else 0
        if len(logs) > 1 and abs(logs[k - 1] - log_ns) <= abs(logs[k] - log_ns):
            k -= 1
        out.append(((log_ns - int(offsets[k]) - t0_ns) * S_PER_NS, data))
    return out


def _attach_acceleration(rec, accel_blocks, accel_names, t0_ns):
    """Contiguous acceleration samples over the displacement span of ``rec`` (in place)."""
    accel_blocks.sort(key=lambda b: b[0])
    stamps = np.array([b[0] for b in accel_blocks], dtype=np.int64)
    widths = np.array([len(b[1]) for b in accel_blocks])
    fs = rec.fs
    if len(stamps) >= 2 and stamps[-1] > stamps[0]:
        measured = float(np.median(widths[:-1] * NS_PER_S / np.diff(stamps).clip(min=1)))
        if abs(measured - rec.fs) > 1e-3 * rec.fs:   # own rate (the rig's is the probes')
            fs = measured
    spans, gaps = _spans(stamps, widths, fs)
    times = [((stamps[a] - t0_ns) * S_PER_NS, (stamps[b] - t0_ns) * S_PER_NS + widths[b] / fs)
             for a, b in spans]
    # The span overlapping the displacement span most.
    overlap = [min(b, rec.t_end) - max(a, rec.t_start) for a, b in times]
    k = int(np.argmax(overlap))
    if overlap[k] <= 0:
        return
    a, b = spans[k]
    data = np.concatenate([blk[1] for blk in accel_blocks[a:b + 1]], axis=0)
    series = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(accel_names)}
    series, t_start = _cut_series(series, fs, times[k][0], rec.t_start, rec.t_end)
    rec.acceleration, rec.acceleration_fs, rec.acceleration_t_start = series, fs, t_start
    rec.acceleration_gaps = [((g - t0_ns) * S_PER_NS, j * S_PER_NS) for g, j in gaps]


def _speed_series(pairs, t0_ns):
    if not pairs:
        return np.empty(0), np.empty(0)
    a = np.array(pairs, dtype=float)
    return (a[:, 0] - t0_ns) * S_PER_NS, a[:, 1]


def _sample_rate(rig_info, stamps, widths):
    """Sample rate from rig_info, cross-checked against the block stamps when possible."""
    declared = rig_info.get('sample_rate') if isinstance(rig_info, dict) else None
    measured = None
    if len(stamps) >= 2 and stamps[-1] > stamps[0]:
        # Median of per-block rates ignores the odd gap.
        per_block = widths[:-1] * NS_PER_S / np.diff(stamps).clip(min=1)
        measured = float(np.median(per_block))
    if declared is not None:
        fs = float(declared)
        if measured is not None and abs(measured - fs) > 1e-3 * fs:
            raise AnalysisError(
                f'rig_info says sample_rate {fs:g} Hz but the block stamps give {measured:g} Hz '
                '(width / stamp difference); the recording is inconsistent')
        return fs
    if measured is None:
        raise AnalysisError(
            'cannot tell the sample rate: rig_info has no sample_rate and there is only one '
            'displacement block; record rig_info or at least two blocks')
    return measured


# ------------------------------------------------------------------------------------------------
# From a bag on disk


def match_topic(available: Mapping[str, object], rel: str) -> str | None:
    """The logged name of a contract topic (exact, or the unique '<ns>/<rel>' match)."""
    clean = {name.lstrip('/'): name for name in available}
    if rel in clean:
        return clean[rel]
    hits = [name for c, name in clean.items() if c.endswith('/' + rel)]
    if len(hits) > 1:
        raise AnalysisError(f"several '{rel}' topics in the recording ({', '.join(hits)}); "
                            'keep one namespace per recording or filter the bag first')
    return hits[0] if hits else None


def _type_matches(type_name, rel):
    """The logged type is the contract's ('pkg/msg/Type'; old bags store 'pkg/Type')."""
    if type_name is None:
        return True
    return type_name.replace('/msg/', '/') == T.TYPES[rel].replace('/msg/', '/')


def load_recording(path: str | os.PathLike, probes: Sequence[str] | None = None,
                   start: float | None = None, end: float | None = None,
                   open_bag: Callable[[str], object] | None = None) -> Recording:
    """Read ``path`` (bag directory or .mcap) through the project's log reader.

    open_bag: callable path -> reader (default ``dualrotor_ros.bag.reader.open_bag``).
    """
    bag_error = ()
    if open_bag is None:
        try:
            from ..bag.reader import BagError, open_bag
        except ImportError as exc:
            raise AnalysisError(f'the log reader dualrotor_ros.bag.reader is not available '
                                f'({exc}); it is needed to read bags') from None
        bag_error = (BagError,)
    try:
        reader = open_bag(str(path))
        available = reader.topics()
        names = {}
        for rel in CONTRACT_TOPICS:
            hit = match_topic(available, rel)
            # A same-named topic of another type is not the rig's (e.g. an IMU's acceleration).
            if hit is not None and _type_matches(getattr(available[hit], 'type', None), rel):
                names[rel] = hit
        if T.DISPLACEMENT not in names:
            listing = ', '.join(f'{k} ({getattr(v, "type", "?")})' for k, v in available.items())
            raise AnalysisError(
                f"no '{T.DISPLACEMENT}' topic ({T.TYPES[T.DISPLACEMENT]}) in {path}; topics "
                f"present: {listing or 'none'}. The analysis needs the probe blocks: record "
                "the rig's default topic set.")
        rec = recording_from_messages(reader.decoded(topics=list(names.values())),
                                      probes=probes, start=start, end=end, source=str(path),
                                      topic_names=names)
        if not rec.rig_info and getattr(reader, 'metadata', None):
            rec.rig_info = _rig_info_from_metadata(reader.metadata)
        return rec
    except bag_error as exc:
        raise AnalysisError(f'cannot read {path}: {exc}') from None


def _rig_info_from_metadata(metadata):
    custom = (metadata or {}).get('custom_data') or {}
    text = custom.get('rig_info') if isinstance(custom, dict) else None
    try:
        return yaml.safe_load(text) or {} if text else {}
    except yaml.YAMLError:
        return {}
