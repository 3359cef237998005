"""Recorder benchmark (not a test): can it keep up, with zero loss, and what does it cost?

Runs the recorder and a rig-like publisher in separate processes on loopback (own ROS domain,
LOCALHOST discovery). The default rig rate is 50 PointCloud2 blocks/s of 200 samples x 10 float64
probes (16 kB each) plus ~400 small messages/s; the benchmark plays that at x1 and at x20 (or the
scales given) and prints, per scale: messages/s and MB/s written, lost messages, and the recorder's
CPU share of one core (psutil, user+system, over the publishing window).

    .venv/bin/python benchmarks/bench_recorder.py [--duration 10] [--scales 1 20]
"""
import argparse
import glob
import json
import os
import shutil
import sys
import tempfile
import time

import psutil

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))

from support.bagtools import start_publisher  # noqa: E402
from support.recorder import sequences_mcap, start_recorder  # noqa: E402

DOMAIN_ID = 60
SMALL_RATE_HZ = 400.0


def run(scale, duration_s, workdir):
    bag = os.path.join(workdir, f'x{scale:g}')
    recorder = start_recorder(DOMAIN_ID, bag)
    proc = psutil.Process(recorder.pid)
    summary = os.path.join(workdir, f'published_x{scale:g}.json')
    publisher = start_publisher(DOMAIN_ID, duration_s, summary, rate_scale=scale,
                                keyphasor_rate_hz=SMALL_RATE_HZ)
    # measure inside the publishing window: the publisher starts once the recorder subscribed
    while not glob.glob(os.path.join(bag, '*.mcap')):
        time.sleep(0.05)
    time.sleep(1.5)
    cpu0, t0 = proc.cpu_times(), time.monotonic()
    publisher_proc = psutil.Process(publisher.pid)
    pub_cpu0 = publisher_proc.cpu_times()
    time.sleep(max(1.0, duration_s - 2.0))
    cpu1, t1 = proc.cpu_times(), time.monotonic()
    pub_cpu1 = publisher_proc.cpu_times()
    publisher.communicate(timeout=120)
    recorder.send_signal(2)
    recorder.communicate(timeout=60)
    with open(summary) as f:
        published = json.load(f)
    (mcap_file,) = glob.glob(os.path.join(bag, '*.mcap'))
    got = sequences_mcap(mcap_file)
    recorded_blocks = len(got['/displacement'])
    recorded_small = len(got['/inner/keyphasor'])
    lost = (published['blocks'] - recorded_blocks) + (published['keyphasor'] - recorded_small)
    in_order = got['/displacement'] == list(range(recorded_blocks))
    cpu = (cpu1.user + cpu1.system - cpu0.user - cpu0.system) / (t1 - t0)
    pub_cpu = (pub_cpu1.user + pub_cpu1.system - pub_cpu0.user - pub_cpu0.system) / (t1 - t0)
    messages = recorded_blocks + recorded_small
    payload_mb = recorded_blocks * 16_249 / 1e6 + recorded_small * 60 / 1e6
    size_mb = sum(os.path.getsize(os.path.join(bag, n)) for n in os.listdir(bag)) / 1e6
    print(f'x{scale:<4g} published {published["blocks"]} blocks + {published["keyphasor"]} small'
          f' in {duration_s:.0f} s | recorded {messages / duration_s:8.0f} msg/s, '
          f'{payload_mb / duration_s:6.2f} MB/s payload, bag {size_mb:.1f} MB (zstd) | '
          f'lost {lost}, blocks in order: {in_order} | recorder CPU {100 * cpu:5.1f} % of a core'
          f' (publisher {100 * pub_cpu:.0f} %)', flush=True)
    return lost


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=10.0)
    parser.add_argument('--scales', type=float, nargs='+', default=[1.0, 20.0])
    args = parser.parse_args()
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    workdir = tempfile.mkdtemp(prefix='bench_recorder_')
    try:
        lost = [run(scale, args.duration, workdir) for scale in args.scales]
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return 0 if not any(lost) else 1


if __name__ == '__main__':
    sys.exit(main())
