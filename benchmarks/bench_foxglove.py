"""foxglove_server benchmark (not a test): what forwarding the live rig costs, and whether a slow
client costs anyone else anything.

Per run: the rig (config/rig.yaml, real-time factor 1) and foxglove_server in their own processes
(own ROS domain, LOCALHOST discovery), one WebSocket client subscribed to every channel and
reading. Over --duration s it measures the server's CPU share of one core (psutil, user+system)
and counts the displacement blocks that reached the client (decoded stamps: a lost block is a
gap). Then a second client subscribes to everything and stops reading for --stall s; the first
client's stream must stay whole, the stalled client's lost blocks are counted from its own stamps
once it reads again, and the server's diagnostics must report it. Prints each run and the
medians.

    .venv/bin/python benchmarks/bench_foxglove.py [--duration 60] [--stall 20] [--runs 3]
"""
import argparse
import json
import os
import statistics
import struct
import sys
import time

import psutil

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))

from support.foxglove import STORE, Client, ServerProcess  # noqa: E402
from support.rig import RigProcess  # noqa: E402

DOMAIN_ID = 119
SAMPLE_PERIOD_NS = 100_000
STAMP = struct.Struct('<iI')   # after the 4-byte CDR header: header.stamp sec, nanosec


def stamps_widths(messages):
    """(stamp ns, width) of raw PointCloud2 CDR payloads, decoded only as far as needed."""
    if not messages:
        return []
    width = STORE.deserialize_cdr(messages[0][1], 'sensor_msgs/msg/PointCloud2').width
    return [(sec * 1_000_000_000 + nanosec, width)
            for sec, nanosec in (STAMP.unpack_from(data, 4) for _, data in messages)]


def lost_blocks(messages):
    """Blocks missing between the first and the last one received."""
    sw = stamps_widths(messages)
    if len(sw) < 2:
        return None
    span = (sw[-1][0] - sw[0][0]) // (sw[0][1] * SAMPLE_PERIOD_NS) + 1
    return int(span - len(set(s for s, _ in sw)))


def rig_counters(client):
    """late_blocks, slips of the rig's last diagnostics received by the client."""
    for _, data in reversed(client.received('/diagnostics')):
        msg = STORE.deserialize_cdr(data, 'diagnostic_msgs/msg/DiagnosticArray')
        if msg.status and msg.status[0].name.endswith('/rig'):
            values = {kv.key: kv.value for kv in msg.status[0].values}
            return int(values['late_blocks']), int(values['slips'])
    return None


def server_reports(client):
    for _, data in reversed(client.received('/diagnostics')):
        msg = STORE.deserialize_cdr(data, 'diagnostic_msgs/msg/DiagnosticArray')
        if msg.status and msg.status[0].name.endswith('/foxglove_server'):
            return {kv.key: kv.value for kv in msg.status[0].values}
    return {}


def run(duration_s, stall_s):
    rig = RigProcess(DOMAIN_ID, params_file='config/rig.yaml')
    server = ServerProcess(DOMAIN_ID)
    clients = []
    try:
        url = server.wait_url()
        reader = Client(url)
        clients.append(reader)
        reader.wait_channels(['/displacement', '/diagnostics', '/joint_states'],
                             timeout=600)
        time.sleep(2.0)   # every rig topic discovered and advertised
        with reader.lock:
            topics = sorted({c['topic'] for c in reader.channels.values()})
        reader.subscribe(*topics)
        reader.wait(lambda: len(reader.messages.get('/displacement', [])) > 50, 60, 'blocks')
        before = rig_counters(reader)
        proc = psutil.Process(server.proc.pid)
        cpu0, wall0 = sum(proc.cpu_times()[:2]), time.monotonic()
        n0 = len(reader.received('/displacement'))
        time.sleep(duration_s)
        cpu = (sum(proc.cpu_times()[:2]) - cpu0) / (time.monotonic() - wall0)
        window = reader.received('/displacement')[n0:]
        during = rig_counters(reader)
        result = {'server_cpu_percent': 100.0 * cpu, 'blocks': len(window),
                  'blocks_lost': lost_blocks(window), 'topics': len(topics),
                  'rig_late_blocks_forwarding': during[0] - before[0] if before and during
                  else None}

        # A client that subscribes to everything and stops reading.
        # no keepalive: its pong would wait behind the frames it does not read
        stalled = Client(url, read=False, max_queue=1, ping_interval=None)
        clients.append(stalled)
        with reader.lock:
            channels = list(reader.channels.values())
        stalled.subscriptions = {c['id']: c['topic'] for c in channels}
        stalled.send({'op': 'subscribe', 'subscriptions': [
            {'id': c['id'], 'channelId': c['id']} for c in channels]})
        n1 = len(reader.received('/displacement'))
        time.sleep(stall_s)
        stalled.reader.start()   # reads again: what it lost shows as gaps in its stamps
        time.sleep(5.0)
        healthy = reader.received('/displacement')[n1:]
        after = rig_counters(reader)
        reports = server_reports(reader)
        result.update({
            'healthy_blocks_lost_during_stall': lost_blocks(healthy),
            'stalled_client_blocks_lost': lost_blocks(stalled.received('/displacement')),
            'server_slow_client_reports': int(reports.get('slow_client_outbox_full_reports', 0)),
            'rig_late_blocks_stall': after[0] - during[0] if during and after else None,
            'rig_slips_total': after[1] - before[1] if before and after else None,
        })
        return result
    finally:
        for c in clients:
            c.close()
        server.stop()
        rig.stop()


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--duration', type=float, default=60.0, help='forwarding window, s')
    p.add_argument('--stall', type=float, default=20.0, help='how long the slow client stalls')
    p.add_argument('--runs', type=int, default=3)
    p.add_argument('--json', action='store_true')
    a = p.parse_args()
    results = []
    for i in range(a.runs):
        r = run(a.duration, a.stall)
        results.append(r)
        text = ', '.join(f'{k} {v:.3g}' if isinstance(v, float) else f'{k} {v}'
                         for k, v in r.items())
        print(f'run {i + 1}: {text}', flush=True)
    medians = {k: statistics.median(r[k] for r in results if r[k] is not None)
               for k in results[0] if any(r[k] is not None for r in results)}
    print('median: ' + ', '.join(f'{k} {v:.3g}' for k, v in medians.items()))
    print(f'machine load (1/5/15 min): {os.getloadavg()}, {psutil.cpu_count()} cores')
    if a.json:
        print(json.dumps({'runs': results, 'median': medians}))


if __name__ == '__main__':
    main()
