"""How many rigs hold real time on this machine, and the CPU each takes.

    python benchmarks/bench_fleet.py [--max-rigs 6] [--window 20] [--settle 10]

Starts 1, 2, ... rigs (each in its own namespace /rig_k, no recorder, no vibration node, as
`dualrotor fleet --recorder none --no-vibration` does) on ROS_DOMAIN_ID 171 with one reliable
displacement subscriber per rig, lets them settle, then over a window reads each rig's
`diagnostics` (slips, real-time factor) and its process CPU time (/proc). A fleet size holds real
time when no rig reported a slip in the window and every rig's sim time advanced by at least
0.99 s per wall second between its first and last report of the window. Stops at the first
size that does not hold.
"""
import argparse
import math
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))
from support.domains import DOMAINS  # noqa: E402

DOMAIN = DOMAINS['bench_fleet'][0]
TICKS = os.sysconf('SC_CLK_TCK')


def cpu_s(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def env():
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                PYTHONUNBUFFERED='1')


class Listener:
    def __init__(self, namespaces):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import PointCloud2
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=DOMAIN)
        self.node = rclpy.create_node('bench_fleet', context=self.ctx)
        self.blocks = {ns: 0 for ns in namespaces}
        self.diag = {ns: [] for ns in namespaces}
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        for ns in namespaces:
            self.node.create_subscription(PointCloud2, f'{ns}/displacement',
                                          lambda m, ns=ns: self._block(ns), qos)
            self.node.create_subscription(DiagnosticArray, f'{ns}/diagnostics',
                                          lambda m, ns=ns: self._diag(ns, m), 10)
        self.ex = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def _block(self, ns):
        self.blocks[ns] += 1

    def _diag(self, ns, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'slips' in values and 'sim_time_s' in values:
                self.diag[ns].append((time.monotonic(), values))

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def _float(values, *keys):
    for k in keys:
        if k in values:
            try:
                return float(values[k])
            except ValueError:
                pass
    return math.nan


def measure(n, window, settle):
    namespaces = [f'/rig_{i + 1}' for i in range(n)]
    procs = [subprocess.Popen([sys.executable, '-m', 'dualrotor_ros.nodes.rig', '--namespace', ns,
                               '--ros-args', '-p', 'scenario:=S2'], env=env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True) for ns in namespaces]
    listener = Listener(namespaces)
    try:
        deadline = time.monotonic() + 300
        while min(listener.blocks.values()) == 0 and time.monotonic() < deadline:
            listener.spin(0.5)
        listener.spin(settle)
        t0 = time.monotonic()
        c0 = [cpu_s(p.pid) for p in procs]
        b0 = dict(listener.blocks)
        listener.spin(window)
        wall = time.monotonic() - t0
        cpu = [(cpu_s(p.pid) - c) / wall for p, c in zip(procs, c0)]
        rows = []
        for ns in namespaces:
            inside = [v for t, v in listener.diag[ns] if t >= t0]
            if len(inside) < 2:
                rows.append((ns, 0.0, math.nan, math.nan))
                continue
            a, b = inside[0], inside[-1]
            # sim seconds per wall second between the first and last report of the window
            rtf = ((_float(b, 'sim_time_s') - _float(a, 'sim_time_s'))
                   / (_float(b, 'wall_time_s') - _float(a, 'wall_time_s')))
            slipped = _float(b, 'slips') - _float(a, 'slips')
            rows.append((ns, (listener.blocks[ns] - b0[ns]) / wall, rtf, slipped))
        return rows, cpu
    finally:
        listener.close()
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--max-rigs', type=int, default=6)
    ap.add_argument('--window', type=float, default=20.0, help='measured wall seconds')
    ap.add_argument('--settle', type=float, default=10.0, help='wall seconds before it')
    a = ap.parse_args()
    if not (1 <= a.max_rigs <= 32 and 1 <= a.window <= 3600 and 0 <= a.settle <= 3600):
        print('bench_fleet: --max-rigs 1..32, --window 1..3600 s, --settle 0..3600 s',
              file=sys.stderr)
        return 2
    print(f'{os.cpu_count()} cores; window {a.window:g} s after {a.settle:g} s')
    for n in range(1, a.max_rigs + 1):
        rows, cpu = measure(n, a.window, a.settle)
        holds = all(slipped == 0 and rtf >= 0.99 for _, _, rtf, slipped in rows)
        print(f'{n} rig(s): ' + ', '.join(
            f'{ns} {rate:.1f} blocks/s rtf {rtf:.3f} slips {slipped:g} cpu {c * 100:.1f} %'
            for (ns, rate, rtf, slipped), c in zip(rows, cpu))
              + f'; mean CPU per rig {100 * sum(cpu) / n:.1f} % -> '
              + ('holds real time' if holds else 'does NOT hold real time'))
        if not holds:
            break
    return 0


if __name__ == '__main__':
    sys.exit(main())
