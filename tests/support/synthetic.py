"""Synthetic rig recordings with known content: a test fixture for the analysis.

Writes the topic contract (topics.py) through the project's bag writer, without ROS: each
probe carries a known 1X (and 2X) vector of its rotor, plus keyphasors, joint_states and
rig_info. The speed may ramp linearly (run-up / coast-down).
"""
import numpy as np
import yaml

from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract.units import M_PER_UM, RAD_S_PER_RPM

DEFAULT_PROBES = ('inner_disk_x', 'inner_disk_y', 'outer_rotor_x', 'outer_rotor_y')


def probe_layout(names=DEFAULT_PROBES):
    """rig_info probe entries: x horizontal (0 rad), y vertical up (pi/2)."""
    out = []
    for n in names:
        body = n.rsplit('_', 1)[0]
        out.append({'name': n, 'body': body, 'angle_rad': 0.0 if n.endswith('_x') else np.pi / 2})
    return out


def rotor_angle(t, rpm_start, rpm_end=None, duration=None):
    """Shaft angle (rad) for a linear speed ramp from rpm_start to rpm_end over duration."""
    w0 = rpm_start * RAD_S_PER_RPM
    if rpm_end is None or duration is None:
        return w0 * t, np.full_like(t, w0)
    a = (rpm_end - rpm_start) * RAD_S_PER_RPM / duration
    return w0 * t + 0.5 * a * t ** 2, w0 + a * t


def keyphasor_times(t_end, rpm_start, rpm_end=None, duration=None):
    """Instants where the shaft angle crosses multiples of 2 pi (exact for the ramp)."""
    w0 = rpm_start * RAD_S_PER_RPM
    theta_end = rotor_angle(np.array([t_end]), rpm_start, rpm_end, duration)[0][0]
    k = np.arange(0, int(theta_end / (2 * np.pi)) + 1) * 2 * np.pi
    if rpm_end is None or duration is None or rpm_end == rpm_start:
        return k / w0
    a = (rpm_end - rpm_start) * RAD_S_PER_RPM / duration
    return (-w0 + np.sqrt(w0 ** 2 + 2 * a * k)) / a


def synthetic_signals(duration=2.0, fs=2000.0, rpm_inner=3000.0, ratio=1.2, rpm_inner_end=None,
                      amp_um_pp=(40.0, 30.0), lag_deg=(60.0, 150.0), amp2x_um_pp=4.0,
                      noise_um=0.0, seed=0):
    """(t, {probe: m}, {rotor: kp times}, {rotor: omega(t)}) with forward 1X orbits.

    Probe x of rotor r reads (A/2) cos(theta_r - lag) and y reads (A/2) sin(theta_r - lag), so
    x has 1X lag ``lag`` and y lag ``lag + 90`` (a forward circle), plus a 2X on x.
    """
    t = np.arange(int(round(duration * fs))) / fs
    sig, kps, speeds = {}, {}, {}
    rng = np.random.default_rng(seed)
    for r, scale, base, a, lag in zip(T.ROTORS, (1.0, ratio), ('inner_disk', 'outer_rotor'),
                                      amp_um_pp, lag_deg):
        end = None if rpm_inner_end is None else rpm_inner_end * scale
        theta, omega = rotor_angle(t, rpm_inner * scale, end, duration)
        kps[r] = keyphasor_times(t[-1], rpm_inner * scale, end, duration)
        speeds[r] = omega
        ph = theta - np.radians(lag)
        sig[base + '_x'] = 0.5e-6 * a * np.cos(ph) + 0.5e-6 * amp2x_um_pp * np.cos(2 * theta)
        sig[base + '_y'] = 0.5e-6 * a * np.sin(ph)
        if noise_um:
            for p in (base + '_x', base + '_y'):
                sig[p] = sig[p] + noise_um * M_PER_UM * rng.standard_normal(len(t))
    return t, sig, kps, speeds


def write_bag(path, t, signals, keyphasors=None, speeds=None, fs=None, block=100,
              t0_s=100.0, drop_blocks=(), omit=(), rig_info_extra=None):
    """Write arrays as a contract bag at path (directory). Returns the rig_info dict.

    drop_blocks: block indices left out (to make gaps); omit: contract topics not written.
    """
    from dualrotor_ros.bag import cdr
    from dualrotor_ros.bag.writer import BagWriter

    names = tuple(signals)
    layout = T.PointCloudLayout(names)
    data = np.column_stack([signals[n] for n in names])
    fs = float(fs if fs is not None else 1.0 / (t[1] - t[0]))
    rig_info = {'sample_rate': fs, 'probes': probe_layout(names), 'scenario': 'synthetic'}
    rig_info.update(rig_info_extra or {})
    events = []                                  # (time ns, topic, message)

    def header(ts, frame):
        sec, nsec = T.split_stamp(ts)
        return {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': frame}

    if T.RIG_INFO not in omit:
        events.append((int(t0_s * 1e9), T.RIG_INFO, {'data': yaml.safe_dump(rig_info)}))
    if T.DISPLACEMENT not in omit:
        for b, i0 in enumerate(range(0, len(t), block)):
            if b in drop_blocks:
                continue
            chunk = data[i0:i0 + block]
            ts = t0_s + t[i0]
            msg = layout.message_dict(header(ts, T.PROBE_FRAME), chunk)
            # logged when the block is complete, like the rig publishes it
            events.append((int(round((ts + len(chunk) / fs) * 1e9)), T.DISPLACEMENT, msg))
    for r, kp in (keyphasors or {}).items():
        if T.KEYPHASOR[r] in omit:
            continue
        for k in kp:
            ts = t0_s + k
            events.append((int(round(ts * 1e9)), T.KEYPHASOR[r],
                           {'header': header(ts, T.KEYPHASOR_FRAME[r]),
                            'time_ref': {'sec': T.split_stamp(ts)[0],
                                         'nanosec': T.split_stamp(ts)[1]},
                            'source': T.KEYPHASOR_SOURCE[r]}))
    if speeds and T.JOINT_STATES not in omit:
        step = max(1, int(fs / 100))             # 100 Hz, like a joint_states publisher
        for i in range(0, len(t), step):
            ts = t0_s + t[i]
            events.append((int(round(ts * 1e9)), T.JOINT_STATES,
                           {'header': header(ts, ''), 'name': list(T.ROTOR_JOINTS),
                            'position': [0.0, 0.0],
                            'velocity': [float(speeds[r][i]) for r in T.ROTORS],
                            'effort': []}))
    events.sort(key=lambda e: e[0])
    with BagWriter(str(path)) as w:
        for topic in sorted({e[1] for e in events}):
            w.add_topic(topic, T.TYPES[topic])
        for ns, topic, msg in events:
            w.write(topic, cdr.encode(T.TYPES[topic], msg), ns)
    return rig_info


def write_synthetic_bag(path, duration=2.0, fs=2000.0, block=100, **kw):
    """A contract bag of synthetic_signals(...); returns (rig_info, t, signals, kps, speeds)."""
    write_opts = {k: kw.pop(k) for k in ('drop_blocks', 'omit', 't0_s') if k in kw}
    t, sig, kps, speeds = synthetic_signals(duration, fs, **kw)
    info = write_bag(path, t, sig, kps, speeds, fs=fs, block=block, **write_opts)
    return info, t, sig, kps, speeds


def logistic_map(n, r=4.0, x0=0.3, skip=500):
    """n iterates of x -> r x (1 - x) after ``skip``: chaotic at r = 4, periodic below 3.57."""
    x = np.empty(n + skip)
    x[0] = x0
    for i in range(n + skip - 1):
        x[i + 1] = r * x[i] * (1 - x[i])
    return x[skip:]
