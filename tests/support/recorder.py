"""The recorder's test fixtures: start one (alone, or with a live rig for some sim seconds) and
read its bag back with mcap and mcap_ros2, independently of the project's reader."""
import contextlib
import signal
import subprocess
import types

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from dualrotor_ros.contract import topics as T
from support.bagtools import REPO, block_sequence, ros_env, script
from support.rig import STARTUP_TIMEOUT_S, ClockWatch, RigProcess


def start_recorder(domain_id, output_dir, *params):
    args = [script('recorder'), '--ros-args', '-p', f'output_dir:={output_dir}']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=ros_env(domain_id), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, cwd=REPO)


def sequences_mcap(path):
    got = {'/displacement': [], '/inner/keyphasor': []}
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=list(got)):
            got[channel.topic].append(block_sequence(msg.data) if channel.topic ==
                                      '/displacement' else msg.time_ref.sec)
    return got


TOPIC = {t: '/' + t for t in T.TYPES if not t.startswith('/')}   # as recorded (no namespace)


@contextlib.contextmanager
def live_recording(bag, domain_id, *rig_params, topics=(T.DISPLACEMENT,)):
    """Recorder, then rig (`-p` rig_params); yields (clock, recorder, rig, and the logs once
    stopped) when the recorder records `topics` of the rig. On a normal exit: SIGTERM to the
    recorder, SIGINT to the rig, both exit 0 without a traceback and the bag is finished."""
    live = types.SimpleNamespace(clock=None, recorder=None, rig=None, recorder_log='',
                                 rig_log='')
    live.recorder = RigProcess(domain_id, f'output_dir:={bag}', command='recorder')
    try:
        live.clock = ClockWatch(domain_id)
        live.clock.wait(lambda: 'recording to' in live.recorder.output(), 60.0, 'the recorder',
                        live.recorder)
        live.rig = RigProcess(domain_id, *rig_params)
        live.clock.wait(lambda: all(f'recording {TOPIC[t]} ' in live.recorder.output()
                                    for t in topics) and live.clock.latest_ns is not None,
                        STARTUP_TIMEOUT_S, 'the recorder to subscribe to the rig',
                        live.recorder, live.rig)
        yield live
        live.recorder.proc.send_signal(signal.SIGTERM)
        live.recorder.proc.wait(timeout=30)
    finally:
        if live.clock is not None:
            live.clock.close()
        rig_code, live.rig_log = live.rig.stop() if live.rig is not None else (None, '')
        recorder_code, live.recorder_log = live.recorder.stop()
    assert recorder_code == 0, live.recorder_log
    assert 'bag finished' in live.recorder_log and 'Traceback' not in live.recorder_log, \
        live.recorder_log
    assert rig_code == 0 and 'Traceback' not in live.rig_log, live.rig_log


def record_live(bag, domain_id, seconds, *rig_params):
    """`live_recording` for `seconds` of sim time after the recorder subscribed to the blocks.
    Returns the logs."""
    with live_recording(bag, domain_id, *rig_params) as live:
        clock = live.clock
        # One block of margin: the subscription was created before this clock reading.
        end_ns = clock.latest_ns + int((seconds + 0.1) * 1e9)
        clock.wait(lambda: clock.latest_ns >= end_ns, 3 * seconds + 30.0,
                   f'{seconds:g} s of sim time', live.recorder, live.rig)
    return live.recorder_log, live.rig_log


# -- readers ---------------------------------------------------------------------------------
def as_bytes(data):
    return data.tobytes() if hasattr(data, 'tobytes') else bytes(data)


def stamp(msg):
    return T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def content(topic, msg):
    """The content of a decoded message as plain values (any decoder's objects)."""
    if topic in (TOPIC[T.DISPLACEMENT], TOPIC[T.ACCELERATION]):
        return {'stamp': stamp(msg), 'frame_id': msg.header.frame_id, 'height': msg.height,
                'width': msg.width, 'is_bigendian': msg.is_bigendian,
                'point_step': msg.point_step, 'row_step': msg.row_step,
                'is_dense': msg.is_dense, 'data': as_bytes(msg.data),
                'fields': [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]}
    if topic in (TOPIC[T.DISPLACEMENT_PREVIEW], TOPIC[T.JOINT_STATES]):
        # float64 arrays as bytes: compared bit for bit
        return {'stamp': stamp(msg), 'frame_id': msg.header.frame_id, 'name': list(msg.name),
                **{k: np.asarray(getattr(msg, k), dtype='<f8').tobytes()
                   for k in ('position', 'velocity', 'effort')}}
    if topic in (TOPIC[T.KEYPHASOR['inner']], TOPIC[T.KEYPHASOR['outer']]):
        return {'stamp': stamp(msg), 'frame_id': msg.header.frame_id, 'source': msg.source,
                'time_ref': T.stamp_to_ns(msg.time_ref.sec, msg.time_ref.nanosec)}
    if topic in (TOPIC[T.RIG_INFO], TOPIC[T.FAULTS]):
        return {'data': msg.data}
    return None   # diagnostics: wall-clock content, not compared


def read_mcap(path):
    """mcap reader, CRCs checked, mcap_ros2 decoding: ({topic: [(log ns, raw, content)]},
    {topic: (schema name, schema text)}, {topic: count from the Statistics record})."""
    messages, schemas = {}, {}
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            messages.setdefault(channel.topic, []).append(
                (message.log_time, message.data, content(channel.topic, msg)))
            schemas[channel.topic] = (schema.name, schema.data.decode())
    counts = {summary.channels[c].topic: n
              for c, n in summary.statistics.channel_message_counts.items() if n}
    return messages, schemas, counts
