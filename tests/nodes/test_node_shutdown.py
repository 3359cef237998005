"""Every node stops cleanly whenever it is told to: each of rig, recorder, replay, ramp, fault,
monitor, vibration and foxglove_server is started and stopped CYCLES times at a random moment
(during the imports, while it builds its node, while a Foxglove client connects, while a bag is
written, mid-ramp, mid-schedule) with SIGINT or SIGTERM, beside two CPU hogs. No output may hold
a traceback, the exit code is that of a clean stop, and every bag the recorder began is complete:
it opens, validates strictly (CRCs, index, statistics, metadata.yaml) and its displacement blocks
are contiguous.

Each process starts with SIGINT and SIGTERM blocked, as a launcher that wants a quiet start does
(launch_guard unblocks them once its handler is in): before that, CPython's own start-up (site,
the editable finder: up to 0.8 s beside the hogs) prints a KeyboardInterrupt traceback that no
project code can prevent. A signal sent then is not lost: it stays pending until the guard.

The eight nodes cycle side by side (one thread each, their cycles one after another), so the
whole test costs about as much as the slowest node's cycles; a shared rig feeds them."""
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import pytest

from support.bagtools import REPO, ros_env, script
from support.domains import DOMAINS
from support.foxglove import URL, Client
from support.rig import Probe, RigProcess
from dualrotor_ros.bag.info import validate_bag
from dualrotor_ros.bag.reader import open_bag

DATA_DOMAIN, REPLAY_DOMAIN, RIG_DOMAIN = DOMAINS['test_node_shutdown']
CYCLES = 30
SEED = 20240523
EXIT_TIMEOUT_S = 60.0
NODES = ('rig', 'recorder', 'replay', 'ramp', 'fault', 'monitor', 'vibration', 'foxglove_server')
# The moment: uniform over [0, 2 x import time + RUNNING_S), the node module's import time
# measured on this host before the hogs start (they and the other cycles about halve the
# speed): imports, start-up and the running state all get hit however slow the host is.
RUNNING_S = 2.5
SIGNALS = (signal.SIGINT, signal.SIGTERM)
BAD_WORDS = ('Traceback', 'Exception ignored', 'InvalidHandle', 'Segmentation fault',
             'terminate called')


def command(node, cycle, work):
    """(argv, domain) of one cycle's process."""
    if node == 'rig':
        return [script('rig')], RIG_DOMAIN
    if node == 'recorder':
        return [script('recorder'), '--ros-args', '-p',
                f'output_dir:={work}/bag_{cycle}'], DATA_DOMAIN
    if node == 'replay':
        return [script('replay'), f'{work}/source', '--loop'], REPLAY_DOMAIN
    if node == 'ramp':
        to = 9000 if cycle % 2 else 11000   # slow ramps, back and forth: always mid-ramp
        return [script('ramp'), '--to-rpm', str(to), '--rate-rpm-per-s', '20'], DATA_DOMAIN
    if node == 'fault':
        return [script('fault'), '--schedule', 'config/faults/unbalance_step.yaml',
                '--relative'], DATA_DOMAIN
    if node == 'monitor':
        return [script('monitor'), '--plain', '--period', '0.5'], DATA_DOMAIN
    if node == 'foxglove_server':
        return [script('foxglove_server'), '--ros-args', '-p', 'port:=0'], DATA_DOMAIN
    return [script(node)], DATA_DOMAIN


def connect_client(log_path, proc):
    """A Foxglove client that connects as soon as the server listens and subscribes to the
    displacement; it only makes load, so a server going away under it is fine."""
    client = None
    try:
        while proc.poll() is None:
            with open(log_path) as f:
                match = URL.search(f.read())
            if match:
                client = Client(match.group(1))
                client.wait_channels(['/displacement'], timeout=10.0)
                client.subscribe('/displacement')
                return client
            time.sleep(0.05)
    except Exception:   # noqa: BLE001 - the server stopping while we connect
        pass
    return client


def wait_for_line(path, text, proc, timeout=EXIT_TIMEOUT_S):
    """Seconds from now until the process's log holds ``text`` (it must, within timeout)."""
    start = time.monotonic()
    while time.monotonic() - start < timeout and proc.poll() is None:
        with open(path) as f:
            if text in f.read():
                return time.monotonic() - start
        time.sleep(0.05)
    raise AssertionError(f'no {text!r} in the log within {timeout:g} s')


def check_bag(path, log):
    """The recorder's bag: complete and contiguous; None if it never began one."""
    if not os.path.exists(path):
        assert 'recording to' not in log, f'{path} missing although the recorder began it'
        return None
    bag = open_bag(path)
    errors, warnings, _ = validate_bag(bag)
    # A topic the recorder registered but got no message on before the stop keeps its schema
    # and channel in the summary only (the writer's last chunk is empty): readers are fine.
    warnings = [(f, w) for f, w in warnings if not (
        'is only in the summary section' in w and '0 messages' in w or w.startswith('schema '))]
    assert not errors and not warnings, (path, errors, warnings)
    assert bag.metadata['message_count'] == bag.message_count == sum(1 for _ in bag.messages())
    blocks = [msg for _, _, msg in bag.decoded(['/displacement'])]
    stamps = np.array([msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                       for msg in blocks], dtype=np.int64)
    widths = np.array([msg.width for msg in blocks], dtype=np.int64)
    # 10 kHz: a block of w samples spans w x 100 us; the next starts where it ended.
    gaps = np.nonzero(stamps[1:] != stamps[:-1] + widths[:-1] * 100_000)[0]
    assert gaps.size == 0, f'{path}: {gaps.size} gaps between displacement blocks'
    return len(blocks)


def import_s(node):
    """Seconds a fresh interpreter takes to import the node's module, now."""
    start = time.monotonic()
    subprocess.run([sys.executable, '-c', f'import dualrotor_ros.nodes.{node}'], cwd=REPO,
                   check=True, timeout=300)
    return time.monotonic() - start


def cycle_node(node, imports, work, rng, failures, bags, phases):
    # Children inherit this thread's signal mask (see the module docstring).
    signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    imports *= 2
    span = imports + RUNNING_S
    for cycle in range(CYCLES):
        argv, domain = command(node, cycle, work)
        delay = rng.uniform(0.0, span)
        signum = rng.choice(SIGNALS)
        log = tempfile.NamedTemporaryFile('w+', suffix=f'.{node}.log', delete=False)
        started = time.monotonic()
        proc = subprocess.Popen(argv, env=ros_env(domain), cwd=REPO, stdout=log,
                                stderr=subprocess.STDOUT, text=True)
        client = None
        if node == 'foxglove_server':
            holder = []
            t = threading.Thread(target=lambda: holder.append(connect_client(log.name, proc)),
                                 daemon=True)
            t.start()
        if node == 'recorder' and cycle % 3 == 0:
            # A third of the recorder's stops come while its bag is being written, however
            # slow the host: from 0.5-2 s after it says it records.
            try:
                delay = wait_for_line(log.name, 'recording to', proc) + rng.uniform(0.5, 2.0)
            except AssertionError as exc:
                proc.kill()
                proc.wait()
                failures.append(f'{node} #{cycle}: {exc}')
                continue
            time.sleep(max(0.0, delay - (time.monotonic() - started)))
        else:
            time.sleep(delay)
        proc.send_signal(signum)
        try:
            code = proc.wait(timeout=EXIT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
            failures.append(f'{node} #{cycle} ({signum.name} after {delay:.2f} s): did not '
                            f'exit within {EXIT_TIMEOUT_S:g} s')
            continue
        finally:
            if node == 'foxglove_server':
                t.join(timeout=15)
                client = holder[0] if holder else None
                if client is not None:
                    try:
                        client.close()
                    except Exception:   # noqa: BLE001 - already closed by the server
                        pass
        with open(log.name) as f:
            output = f.read()
        os.unlink(log.name)
        where = f'{node} #{cycle} ({signum.name} after {delay:.2f} s, exit {code})'
        phases.append((node, delay, delay > imports))
        bad = [w for w in BAD_WORDS if w in output]
        if bad:
            failures.append(f'{where}: {bad} in the output:\n{output}')
        # A clean stop: 0 (stopped), 130 (interrupted before it was up) or, for SIGTERM during
        # the imports (no handler installed yet, nothing open), the default action.
        if code not in (0, 130) and not (code == -signal.SIGTERM and signum == signal.SIGTERM
                                         and '[INFO]' not in output):
            failures.append(f'{where}: not a clean exit code:\n{output}')
        if node == 'recorder':
            try:
                bags.append(check_bag(f'{work}/bag_{cycle}', output))
            except AssertionError as exc:
                failures.append(f'{where}: {exc}')


@pytest.fixture(scope='module')
def world(tmp_path_factory):
    work = tmp_path_factory.mktemp('shutdown')
    source = subprocess.run([script('dualrotor'), 'simulate', '--scenario', 'S2', '--duration',
                             '1', '--out', str(work / 'source')], cwd=REPO, capture_output=True,
                            text=True, timeout=600)
    assert source.returncode == 0, source.stderr
    rig = RigProcess(DATA_DOMAIN)
    probe = Probe(DATA_DOMAIN)
    try:
        probe.wait_started(rig)
        probe.close()
        probe = None
        yield work, rig
    finally:
        if probe is not None:
            probe.close()
        rig.stop()


def test_every_node_stops_cleanly_at_any_moment(world):
    work, rig = world
    rng = random.Random(SEED)
    seeds = {node: rng.random() for node in NODES}
    failures, bags, phases = [], [], []
    imports = {node: import_s(node) for node in NODES}
    hogs = [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(2)]
    try:
        threads = [threading.Thread(target=cycle_node, args=(
            node, imports[node], work, random.Random(seeds[node]), failures, bags, phases))
            for node in NODES]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert not failures, f'{len(failures)} failure(s) (seed {SEED}):\n' + '\n\n'.join(failures)
    assert len(phases) == CYCLES * len(NODES)
    # Both phases were hit: stops before the (doubled) import time and after it.
    late = [up for _, _, up in phases]
    assert 10 <= sum(late) <= len(late) - 10, (imports, phases)
    written = [b for b in bags if b is not None]
    # Stops came while a bag was being written, with blocks in it (a third of the recorder's
    # cycles wait for that).
    assert sum(1 for n in written if n > 0) >= CYCLES // 3, written
    assert rig.proc.poll() is None, rig.output()
    code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log
