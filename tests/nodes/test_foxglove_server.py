"""foxglove_server against the live rig, through a real WebSocket client (the `websockets` package
offering the Foxglove app's subprotocols) and real DDS between real processes: channels with
ros2msg schemas and cdr encoding, the rig's bytes decoded by rosbags, client publish allowed on
the setpoints only, rig parameters through the parameter capability, loopback only by default,
and neither malformed frames nor a client that never reads stall the server or the rig."""
import math
import socket
import time

import numpy as np
import psutil
import pytest
import websockets
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import Float64

from support.foxglove import Client, ServerProcess, float64_cdr
from support.rig import Probe, RigProcess, assert_contiguous, rig_diagnostics
from dualrotor_ros.contract import topics as T
from dualrotor_ros.bag import msgdefs
from support.foxglove import SAMPLE_PERIOD_NS, block_stamps, contiguous

DOMAIN = 110
RIG_TOPICS = ['/displacement', '/displacement/preview', '/inner/keyphasor', '/outer/keyphasor',
              '/joint_states', '/diagnostics', '/rig_info']


@pytest.fixture(scope='module')
def live():
    rig = RigProcess(DOMAIN, params_file='config/rig.yaml')
    server = ServerProcess(DOMAIN)
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        url = server.wait_url()
        yield rig, server, probe, url
    finally:
        probe.close()
        code, log = server.stop()
        rig.stop()
        assert code == 0, log
        assert 'Traceback' not in log, log


def test_channels_stream_and_keyphasors(live):
    _, _, _, url = live
    client = Client(url)
    try:
        client.wait(lambda: client.server_info is not None, 10, 'serverInfo')
        assert client.ws.subprotocol == 'foxglove.sdk.v1'
        assert {'clientPublish', 'parameters'} <= set(client.server_info['capabilities'])
        channels = client.wait_channels(RIG_TOPICS)
        for topic, channel in channels.items():
            type_name = T.TYPES[topic.lstrip('/')]
            assert channel['encoding'] == 'cdr'
            assert channel['schemaEncoding'] == 'ros2msg'
            assert channel['schemaName'] == type_name
            assert channel['schema'] == msgdefs.schema_text(type_name)
        client.subscribe('/displacement', '/inner/keyphasor', '/outer/keyphasor',
                         '/joint_states')
        client.wait(lambda: len(client.messages.get('/displacement', [])) >= 250, 60,
                    '5 s of displacement blocks')
        blocks = client.decoded('/displacement', 'sensor_msgs/msg/PointCloud2')
        assert contiguous(blocks), block_stamps(blocks)
        first = blocks[0]
        assert [f.name for f in first.fields][:2] == ['inner_disk_x', 'inner_disk_y']
        samples = np.frombuffer(first.data, dtype='<f8').reshape(first.width, -1)
        assert np.all(np.isfinite(samples)) and 0 < np.ptp(samples) < 1e-2   # metres

        # Keyphasors: one per revolution of each rotor, at the speed joint_states reports.
        speeds = client.decoded('/joint_states', 'sensor_msgs/msg/JointState')[-1].velocity
        for rotor, omega in zip(T.ROTORS, speeds):
            kp = client.decoded(f'/{T.KEYPHASOR[rotor]}', 'sensor_msgs/msg/TimeReference')
            t = np.array([T.stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec)
                          for m in kp]) * 1e-9
            assert len(t) > 100, rotor
            assert np.median(np.diff(t)) == pytest.approx(2 * math.pi / omega, rel=0.01)
    finally:
        client.close()


def test_client_publish_only_on_setpoints(live):
    _, _, probe, url = live
    client = Client(url)
    with probe.lock:
        secret = probe.node.create_subscription(
            Float64, '/rig/not_a_setpoint',
            lambda m: probe.received.add('/rig/not_a_setpoint', m), 10)
    try:
        client.wait(lambda: client.server_info is not None, 10, 'serverInfo')
        client.advertise(1, 'inner/speed_setpoint')
        client.advertise(2, '/rig/not_a_setpoint')
        client.wait(lambda: any('/rig/not_a_setpoint' in s['message']
                                for s in client.statuses), 10, 'the refusal status')
        target = 1000.0   # rad/s, below the rig's drive.max_speed
        deadline = time.monotonic() + 30
        while True:
            client.publish(1, float64_cdr(target))
            client.publish(2, float64_cdr(target))
            time.sleep(0.5)
            values = [v for _, v in rig_diagnostics(probe.received)]
            if values and float(values[-1]['inner_setpoint_rad_s']) == pytest.approx(target):
                break
            assert time.monotonic() < deadline, 'the rig never took the client setpoint'
        # The rig runs to it (from 1047 rad/s, at the drive's acceleration limit); the refused
        # topic got nothing.
        probe.wait_for(lambda: abs(probe.received.get(T.JOINT_STATES)[-1][1].velocity[0]
                                   - target) < 0.5, 20, 'the inner rotor at the client setpoint')
        assert probe.received.count('/rig/not_a_setpoint') == 0
        assert probe.node.count_publishers('/rig/not_a_setpoint') == 0
    finally:
        with probe.lock:
            probe.node.destroy_subscription(secret)
        probe.send_setpoint('inner', 10000 * math.pi / 30)
        client.close()


def test_rig_parameters_get_set_and_refusals(live):
    _, _, probe, url = live
    client = Client(url)
    try:
        client.wait(lambda: client.server_info is not None, 10, 'serverInfo')
        client.send({'op': 'getParameters', 'parameterNames': ['bearing_3.clearance'],
                     'id': 'get1'})
        client.wait(lambda: client.parameter_values, 15, 'parameterValues')
        rig_value = probe.call(GetParameters, 'get_parameters', GetParameters.Request(
            names=['bearing_3.clearance'])).values[0].double_value
        (value,) = client.parameter_values[-1]['parameters']
        assert value['name'] == 'bearing_3.clearance'
        assert value['value'] == pytest.approx(rig_value)

        # Settable: the rig takes it and the reply carries the rig's value after the set.
        new = rig_value * 1.5
        client.send({'op': 'setParameters', 'id': 'set1', 'parameters': [
            {'name': 'bearing_3.clearance', 'value': new, 'type': 'float64'}]})
        client.wait(lambda: any(m.get('id') == 'set1' for m in client.parameter_values), 15,
                    'the set reply')
        after = probe.call(GetParameters, 'get_parameters', GetParameters.Request(
            names=['bearing_3.clearance'])).values[0].double_value
        assert after == pytest.approx(new)

        # Refused by the rig: the status carries the rig's own reason (asked here directly).
        reason = probe.set_parameters(bearing_3__clearance=-1.0)[0].reason
        assert reason
        client.send({'op': 'setParameters', 'id': 'set2', 'parameters': [
            {'name': 'bearing_3.clearance', 'value': -1.0, 'type': 'float64'}]})
        client.wait(lambda: any(reason in s['message'] for s in client.statuses), 15,
                    f'a status with the reason {reason!r}')
        reply = next(m for m in client.parameter_values if m.get('id') == 'set2')
        assert reply['parameters'][0]['value'] == pytest.approx(new)   # unchanged

        # A change made elsewhere reaches a client subscribed to parameter updates.
        client.send({'op': 'subscribeParameterUpdates', 'parameterNames': [
            'bearing_3.clearance']})
        time.sleep(0.5)
        assert probe.set_parameters(bearing_3__clearance=rig_value)[0].successful
        client.wait(lambda: any(p['name'] == 'bearing_3.clearance'
                                and p['value'] == pytest.approx(rig_value)
                                for m in client.parameter_values if m.get('id') is None
                                for p in m['parameters']), 15, 'the parameter update')
    finally:
        client.close()


def test_default_address_is_loopback_only(live):
    _, server, _, url = live
    port = int(url.rsplit(':', 1)[1])
    listening = [c.laddr for c in psutil.Process(server.proc.pid).net_connections('inet')
                 if c.status == psutil.CONN_LISTEN and c.laddr.port == port]
    assert listening and all(addr.ip == '127.0.0.1' for addr in listening), listening
    others = [a.address for addrs in psutil.net_if_addrs().values() for a in addrs
              if a.family == socket.AF_INET and not a.address.startswith('127.')]
    for address in others:   # where the machine has another interface: nothing answers there
        with socket.socket() as s:
            s.settimeout(2.0)
            assert s.connect_ex((address, port)) != 0, address


def test_malformed_frames_and_a_stalled_client_stall_nothing(live):
    rig, server, probe, url = live
    stalled = Client(url, read=False, max_queue=1)
    stalled.ws.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    healthy = Client(url)
    bad = Client(url)
    try:
        healthy.wait_channels(RIG_TOPICS)
        # The stalled client asks for everything, then never reads again.
        with healthy.lock:
            channels = list(healthy.channels.values())
        stalled.send({'op': 'subscribe', 'subscriptions': [
            {'id': c['id'], 'channelId': c['id']} for c in channels]})
        healthy.subscribe('/displacement')
        probe.clear()
        for frame in ['not json', '{"op": "subscribe"}', '{"op": "no_such_op"}', '{}', '[]',
                      '{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99999}]}',
                      b'', b'\xff\x00\x01', b'\x01\x07\x00\x00\x00' + b'x' * 100,
                      b'\x01' + b'\x00' * 1_000_000]:
            bad.send(frame)
        bad.advertise(5, 'outer/speed_setpoint')
        bad.publish(5, b'\x00\x01')                         # not a Float64
        bad.publish(5, b'\x00\x01\x00\x00' + b'\x00' * 3)   # truncated
        # The healthy client keeps a contiguous stream while the stalled one backs up, and
        # the server reports the stalled client on its diagnostics.
        healthy.wait(lambda: len(healthy.messages.get('/displacement', [])) >= 500, 90,
                     '10 s of displacement blocks at the healthy client')

        def slow_reported():
            diags = [m for _, m in probe.received.get(T.DIAGNOSTICS)
                     if m.status and m.status[0].name.endswith('/foxglove_server')]
            return diags and any(
                kv.key == 'slow_client_outbox_full_reports' and int(kv.value) > 0
                for kv in diags[-1].status[0].values)
        probe.wait_for(slow_reported, 60, 'the slow client on the server diagnostics')
        keys = {kv.key for _, m in probe.received.get(T.DIAGNOSTICS) if m.status
                and m.status[0].name.endswith('/foxglove_server') for kv in m.status[0].values}
        address = '{}:{}'.format(*stalled.ws.socket.getsockname()[:2])
        assert f'slow client {address}' in keys, keys            # that client, and only it
        address = '{}:{}'.format(*healthy.ws.socket.getsockname()[:2])
        assert f'slow client {address}' not in keys, keys
        blocks = healthy.decoded('/displacement', 'sensor_msgs/msg/PointCloud2')
        assert contiguous(blocks), block_stamps(blocks)
        assert_contiguous(probe.received.get(T.DISPLACEMENT), SAMPLE_PERIOD_NS)
        assert rig.proc.poll() is None and server.proc.poll() is None
        # The inner setpoint was not touched by the malformed publishes.
        values = [v for _, v in rig_diagnostics(probe.received)]
        assert float(values[-1]['outer_setpoint_rad_s']) == pytest.approx(12000 * math.pi / 30)
    finally:
        for c in (bad, healthy, stalled):
            c.close()


def test_only_the_sdk_subprotocol_is_accepted(live):
    """foxglove-sdk 0.30 speaks foxglove.sdk.v1 only: a client offering just the older
    foxglove.websocket.v1 (older Lichtblick releases) is refused at the handshake."""
    _, _, _, url = live
    with pytest.raises(websockets.exceptions.InvalidStatus):
        Client(url, subprotocols=['foxglove.websocket.v1'])
    client = Client(url, subprotocols=['foxglove.sdk.v1'])
    client.close()
