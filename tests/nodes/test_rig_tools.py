"""The console tools against the live rig: `monitor` prints a dashboard whose speeds and 1X
vectors match the rig (checked against the analysis package on data received here), and
`ramp` drives the rig at the asked rate (within 1 % on the rig's clock, idle and beside two CPU
hogs: the rig runs the ramp), from the command line and from a YAML profile with its dwell on the
rig's clock."""
import math
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from support.bagtools import REPO, ros_env, script
from support.domains import DOMAINS
from support.rig import Probe, RigProcess, block_samples, speeds_from, stamp_ns
from dualrotor_ros.contract import topics as T
from dualrotor_ros.analysis.vectors import nx_vectors
from dualrotor_ros.nodes.ramp import ramp_end_time

DOMAIN, HOG_DOMAIN = DOMAINS['test_rig_tools']
RPM = 60.0 / (2 * math.pi)   # r/min per rad/s, written out here (independent of units.py)
ROW = re.compile(r'^(\w+)\s+([\d.]+) µm pp\s+([\d.]+) µm pp ∠\s*([\d.]+)°\s+([\d.]+) µm pp ∠\s*'
                 r'([\d.]+)°$')


def run_tool(*args, timeout=60):
    return subprocess.run([script(args[0]), *args[1:]], env=ros_env(DOMAIN), cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def slope_between(t, rpm, low, high):
    """Least-squares r/min per rig second where low < rpm < high."""
    inside = (rpm > low) & (rpm < high)
    assert inside.sum() > 20, (low, high, rpm)
    return np.polyfit(t[inside], rpm[inside], 1)[0]


def wait_until_seen(probe, rotor, rpm):
    """Until the probe's joint_states show the rotor at rpm: a starved test process may lag
    behind the ramp tool that saw it already."""
    probe.wait_for(lambda: len(speeds_from(probe.received)[1]) and abs(
        speeds_from(probe.received)[1][-1, rotor] * RPM - rpm) < 1e-6, 30.0,
        f'the probe to see {rpm} r/min')


def cpu_hogs(n):
    return [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(n)]


def stop_all(procs):
    for p in procs:
        p.kill()
        p.wait()


def last_dashboard(stdout):
    text = stdout.strip().split('\n\n')[-1]
    header, _, *rows = text.splitlines()
    speeds = [float(v) for v in re.findall(r'(\d+\.\d) r/min', header)]
    return speeds, {m.group(1): [float(g) for g in m.groups()[1:]]
                    for m in map(ROW.match, rows) if m}


def test_monitor_and_ramp_on_the_live_rig(tmp_path):
    rig = RigProcess(DOMAIN)
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        names = [p['name'] for p in probe.rig_info()['probes']]
        probe.record(1.0)   # past the start-up transient

        # monitor: a dashboard with both speeds and a row per probe.
        probe.clear()
        done = run_tool('monitor', '--count', '2', '--period', '1.0', '--window', '1.0')
        assert done.returncode == 0, done.stderr
        speeds, rows = last_dashboard(done.stdout)
        assert speeds == [10000.0, 12000.0], done.stdout
        assert sorted(rows) == sorted(names), done.stdout
        for direct, amp_i, lag_i, amp_o, lag_o in rows.values():
            assert 0 < amp_i < direct and 0 < amp_o < direct and lag_i < 360 and lag_o < 360
        # Its 1X of the inner disk against the inner keyphasor, recomputed independently.
        blocks = probe.received.get(T.DISPLACEMENT)[-50:]
        t = np.concatenate([(stamp_ns(m) + np.arange(m.width) * 100_000) * 1e-9
                            for _, m in blocks])
        x = np.concatenate([block_samples(m)[:, 0] for _, m in blocks])
        kp = np.array([stamp_ns(m) for _, m in probe.received.get(T.KEYPHASOR['inner'])]) * 1e-9
        amp, lag = nx_vectors(t, x, kp).mean_vector()
        _, amp_i, lag_i, _, _ = rows[names[0]]
        assert amp_i == pytest.approx(amp, rel=0.05)
        assert abs((lag_i - lag + 180) % 360 - 180) < 5.0

        # ramp from the command line: r/min in, rad/s out, at the asked rate (below the drive's
        # 50 rad/s^2 limit) on the rig's clock (joint_states stamps are sim time).
        probe.clear()
        done = run_tool('ramp', '--rotor', 'inner', '--to-rpm', '10900', '--rate-rpm-per-s', '300')
        assert done.returncode == 0, done.stderr
        wait_until_seen(probe, 0, 10900.0)
        t, w = speeds_from(probe.received)
        rpm = w[:, 0] * RPM
        assert rpm[-1] == pytest.approx(10900.0, abs=1e-6)
        assert slope_between(t, rpm, 10010, 10890) == pytest.approx(300.0, rel=0.01)
        assert np.all(w[:, 1] == w[0, 1])   # the outer rotor was left alone
        check_profile(probe, tmp_path)
    finally:
        probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log


def check_profile(probe, tmp_path):
    """A profile: coast down to 9500 r/min, dwell 0.5 s of rig time, then the outer rotor."""
    profile = tmp_path / 'profile.yaml'
    profile.write_text(yaml.safe_dump([
        {'rotor': 'inner', 'to_rpm': 9500, 'rate_rpm_per_s': 450},
        {'dwell_s': 0.5},
        {'rotor': 'outer', 'from_rpm': 12000, 'to_rpm': 11500, 'rate_rpm_per_s': 400}]))
    start_rpm = speeds_from(probe.received)[1][-1] * RPM
    probe.clear()
    done = run_tool('ramp', '--profile', str(profile))
    assert done.returncode == 0, done.stderr
    wait_until_seen(probe, 1, 11500.0)
    t, w = speeds_from(probe.received)
    rpm = w * RPM
    assert rpm[-1] == pytest.approx([9500.0, 11500.0], abs=1e-6)
    assert slope_between(t, rpm[:, 0], 9510, start_rpm[0] - 10) == pytest.approx(-450, rel=0.01)
    assert slope_between(t, rpm[:, 1], 11510, 11990) == pytest.approx(-400, rel=0.01)
    # The dwell: from the sim instant the inner rotor reached 9500 r/min to the last outer
    # sample still at 12000, at least 0.5 s of rig time (the ramp request then travels).
    k = np.argmax(rpm[:, 0] <= 9500.0 + 1e-9)
    inner_end = ramp_end_time(t[k - 1], w[k - 1, 0], t[k], 9500 / RPM, 450 / RPM)
    outer_start = t[np.nonzero(rpm[:, 1] >= 12000 - 1e-9)[0][-1]]
    assert outer_start - inner_end >= 0.5 - 0.005, (inner_end, outer_start)


def test_ramps_are_exact_beside_two_cpu_hogs(tmp_path):
    # The rig runs the ramp on its own clock: two busy loops on the two cores slow the rig
    # (it may slip) but cannot bend the slope.
    rig = RigProcess(HOG_DOMAIN)
    probe = Probe(HOG_DOMAIN)
    hogs = []
    try:
        probe.wait_started(rig)
        probe.record(1.0)
        hogs = cpu_hogs(2)
        probe.clear()
        done = subprocess.run([script('ramp'), '--to-rpm', '11000', '--rate-rpm-per-s', '300'],
                              env=ros_env(HOG_DOMAIN), cwd=REPO, capture_output=True, text=True,
                              timeout=120)
        assert done.returncode == 0, done.stderr
        wait_until_seen(probe, 0, 11000.0)
        t, w = speeds_from(probe.received)
        rpm = w[:, 0] * RPM
        assert rpm[-1] == pytest.approx(11000.0, abs=1e-6)
        assert slope_between(t, rpm, 10010, 10990) == pytest.approx(300.0, rel=0.01)
    finally:
        stop_all(hogs)
        probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log


def test_ramp_refuses_a_bad_profile(tmp_path):
    profile = tmp_path / 'bad.yaml'
    profile.write_text(yaml.safe_dump([{'rotor': 'middle', 'to_rpm': 100, 'rate_rpm_per_s': 1}]))
    done = run_tool('ramp', '--profile', str(profile))
    assert done.returncode == 2 and "rotor must be 'inner' or 'outer'" in done.stderr
    done = run_tool('ramp', '--rotor', 'inner')
    assert done.returncode == 2 and '--to-rpm' in done.stderr


def test_ramp_refuses_what_the_rig_cannot_do():
    rig = RigProcess(DOMAIN, 'drive.max_acceleration:=20.0')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        done = run_tool('ramp', '--to-rpm', '11000', '--rate-rpm-per-s', '300')
        # 20 rad/s^2 is 190.99 r/min/s.
        assert done.returncode == 1 and 'drive.max_acceleration (190.986 r/min/s)' in \
            done.stderr, done.stderr
        assert done.stderr.count('\n') == 1, done.stderr
        done = run_tool('ramp', '--to-rpm', '30000', '--rate-rpm-per-s', '100')
        assert done.returncode == 1 and 'drive.max_speed' in done.stderr, done.stderr
        _, w = speeds_from(probe.record_blocks(10))
        assert np.all(w[:, 0] * RPM == pytest.approx(10000.0))   # nothing was sent
    finally:
        probe.close()
        rig.stop()


def test_ramp_end_time_of_a_linear_ramp():
    # 10 rad/s^2 from 95 rad/s at t = 1.0: 100 rad/s at 1.5 s, between the samples 1.0 and 2.0.
    assert ramp_end_time(1.0, 95.0, 2.0, 100.0, 10.0) == pytest.approx(1.5)
    assert ramp_end_time(1.0, 105.0, 2.0, 100.0, 10.0) == pytest.approx(1.5)   # down
    assert ramp_end_time(1.0, 50.0, 2.0, 100.0, 10.0) == 2.0    # never past the sample at it
