"""Helpers for the Foxglove tests (no tests here): a Foxglove WebSocket client on the `websockets`
package offering the subprotocols the Foxglove app offers, and the server as a subprocess.

Protocol (foxglove.sdk.v1 / ws-protocol): JSON text frames with an `op`; server binary frames
0x01 message data = u8 op, u32 subscription id, u64 log time ns, payload; client binary frames
0x01 = u8 op, u32 client channel id, payload."""
import json
import re
import struct
import threading
import time

import numpy as np
import websockets.sync.client
from rosbags.typesys import Stores, get_typestore

from dualrotor_ros.contract import topics as T
from support.rig import RigProcess

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']   # what the Foxglove app offers
STORE = get_typestore(Stores.ROS2_JAZZY)   # an independent CDR decoder
URL = re.compile(r'^foxglove_server: (ws://\S+)$', re.M)


class ServerProcess(RigProcess):
    """`foxglove_server` on a free port; `url` once it listens."""

    def __init__(self, domain_id, *params):
        super().__init__(domain_id, 'port:=0', *params, command='foxglove_server')

    def wait_url(self, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            match = URL.search(self.output())
            if match:
                return match.group(1)
            if self.proc.poll() is not None:
                raise AssertionError(f'foxglove_server exited:\n{self.output()}')
            time.sleep(0.1)
        raise AssertionError(f'foxglove_server did not listen:\n{self.output()}')


class Client:
    """A Foxglove WebSocket client; a thread files every frame as it arrives."""

    def __init__(self, url, subprotocols=SUBPROTOCOLS, read=True, **options):
        # legacy=True: a connection outside a `with` block, closed by close().
        self.ws = websockets.sync.client.connect(url, subprotocols=subprotocols, max_size=None,
                                                 legacy=True, **options)
        self.lock = threading.Lock()
        self.server_info = None
        self.channels = {}            # channel id -> advertised dict
        self.statuses = []            # status messages
        self.parameter_values = []    # parameterValues messages
        self.messages = {}            # topic -> [(log time ns, payload bytes)]
        self.subscriptions = {}       # subscription id -> topic
        self.next_id = 1
        self.reader = threading.Thread(target=self._read, daemon=True)
        if read:
            self.reader.start()

    def _read(self):
        try:
            for frame in self.ws:
                self._file(frame)
        except websockets.exceptions.ConnectionClosed:
            pass

    def _file(self, frame):
        with self.lock:
            if isinstance(frame, str):
                msg = json.loads(frame)
                op = msg.get('op')
                if op == 'serverInfo':
                    self.server_info = msg
                elif op == 'advertise':
                    self.channels.update({c['id']: c for c in msg['channels']})
                elif op == 'status':
                    self.statuses.append(msg)
                elif op == 'parameterValues':
                    self.parameter_values.append(msg)
            elif frame and frame[0] == 0x01:
                sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
                topic = self.subscriptions.get(sub_id)
                if topic is not None:
                    self.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))

    def wait(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while True:
            with self.lock:
                if predicate():
                    return
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
            time.sleep(0.05)

    def channel(self, topic):
        with self.lock:
            return next((c for c in self.channels.values() if c['topic'] == topic), None)

    def wait_channels(self, topics, timeout=60.0):
        self.wait(lambda: all(any(c['topic'] == t for c in self.channels.values())
                              for t in topics), timeout, f'channels {topics}')
        return {t: self.channel(t) for t in topics}

    def subscribe(self, *topics):
        subs = []
        with self.lock:
            for topic in topics:
                channel = next(c for c in self.channels.values() if c['topic'] == topic)
                self.subscriptions[self.next_id] = topic
                subs.append({'id': self.next_id, 'channelId': channel['id']})
                self.next_id += 1
        self.send({'op': 'subscribe', 'subscriptions': subs})

    def received(self, topic):
        with self.lock:
            return list(self.messages.get(topic, []))

    def decoded(self, topic, type_name):
        """Messages of a topic decoded from the received bytes by rosbags (independent CDR)."""
        return [STORE.deserialize_cdr(data, type_name) for _, data in self.received(topic)]

    def send(self, msg):
        self.ws.send(json.dumps(msg) if isinstance(msg, dict) else msg)

    def advertise(self, channel_id, topic, schema_name='std_msgs/msg/Float64', encoding='cdr'):
        self.send({'op': 'advertise', 'channels': [{
            'id': channel_id, 'topic': topic, 'encoding': encoding, 'schemaName': schema_name}]})

    def publish(self, channel_id, payload):
        self.ws.send(struct.pack('<BI', 0x01, channel_id) + payload)

    def close(self):
        self.ws.close()
        if self.reader.is_alive():
            self.reader.join(timeout=5)


def float64_cdr(value):
    """std_msgs/Float64 CDR bytes (little-endian encapsulation), written by hand."""
    return b'\x00\x01\x00\x00' + struct.pack('<d', value)


SAMPLE_PERIOD_NS = 100_000    # config/rig.yaml: 10 kHz


def block_stamps(blocks):
    """(stamps ns, widths) of decoded PointCloud2 blocks."""
    return (np.array([T.stamp_to_ns(b.header.stamp.sec, b.header.stamp.nanosec)
                      for b in blocks], dtype=np.int64),
            np.array([b.width for b in blocks], dtype=np.int64))


def contiguous(blocks):
    stamps, widths = block_stamps(blocks)
    return len(stamps) > 1 and bool(np.all(stamps[1:] == stamps[:-1] + widths[:-1]
                                           * SAMPLE_PERIOD_NS))
