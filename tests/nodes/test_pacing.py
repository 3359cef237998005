"""The rig's real-time pacer (nodes/pacing.py, no ROS) on a fake clock: deadlines by sample
index against the anchor, no drift, catch-up without sleeping, slips counted and re-anchored,
pause/resume, rate change, flat out. Expected times are worked out by hand from the rates."""
import math

import pytest

from dualrotor_ros.nodes.pacing import Pacer

BLOCK = 200
RATE = 10_000.0     # Hz: a block is 20 ms of sim time
PERIOD = 0.02


class FakeClock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


def run_blocks(pacer, clock, n, sample=0, cost_s=0.0):
    """Drive the pacer like the stepping loop: sleep as told, 'compute' each block in cost_s.
    Returns the wall times at which the blocks were computed and the last sample index."""
    times = []
    while len(times) < n:
        d = pacer.next(sample)
        if d.wait_s > 0:
            clock.t += d.wait_s
            continue
        times.append(clock.t)
        clock.t += cost_s
        sample += BLOCK
    return times, sample


def test_deadlines_count_samples_from_the_anchor_without_drift():
    clock = FakeClock()
    pacer = Pacer(BLOCK, RATE, 1.0, clock=clock)
    pacer.anchor(0)
    times, _ = run_blocks(pacer, clock, 1000, cost_s=0.003)
    # Block k (starting at sample 200 k) is computed when its end is due: 100 + 0.02 (k + 1).
    assert times[0] == pytest.approx(100.02, abs=1e-12)
    assert times[-1] == pytest.approx(100.0 + PERIOD * 1000, abs=1e-9)
    assert pacer.late_blocks == 0 and pacer.slips == 0 and pacer.lag_s == 0.0


def test_first_call_anchors_and_waits_one_block():
    clock = FakeClock(5.0)
    pacer = Pacer(BLOCK, RATE, 2.0, clock=clock)
    d = pacer.next(400)
    assert pacer.anchored and pacer.anchor_sample == 400
    assert d.wait_s == pytest.approx(0.01) and not d.catching_up   # 20 ms sim at 2x


def test_a_stall_is_caught_up_without_sleeping_and_nothing_is_skipped():
    clock = FakeClock(0.0)
    pacer = Pacer(BLOCK, RATE, 1.0, max_lag_s=0.5, clock=clock)
    pacer.anchor(0)
    _, sample = run_blocks(pacer, clock, 10)          # t = 0.2, sample 2000
    clock.t += 0.3                                    # a 300 ms stall
    decisions = []
    while True:
        d = pacer.next(sample)
        if d.wait_s > 0:
            break
        decisions.append(d)
        sample += BLOCK
        clock.t += 0.001                              # each block costs 1 ms
    # Blocks due at 0.22, 0.24, ..., 0.50 s: 15 of them, stepped back to back at 1 ms each
    # (done at 0.515 s, before the next one is due at 0.52 s).
    assert len(decisions) == 15
    assert all(d.catching_up for d in decisions[:-1]) and not decisions[-1].catching_up
    # Lag of the k-th: 0.28 - 0.019 k s, above one block period (20 ms) for k = 0..13.
    assert pacer.slips == 0 and pacer.late_blocks == 14
    assert sample == 2000 + 15 * BLOCK                    # consecutive samples, none skipped
    # Back on the original schedule: the next block is due at its anchored time.
    assert pacer.due(sample) == pytest.approx(sample / RATE + PERIOD)


def test_beyond_max_lag_it_slips_reanchors_and_reports():
    clock = FakeClock(0.0)
    pacer = Pacer(BLOCK, RATE, 1.0, max_lag_s=0.5, clock=clock)
    pacer.anchor(0)
    _, sample = run_blocks(pacer, clock, 5)   # t = 0.1
    clock.t += 2.0
    d = pacer.next(sample)
    # The block at sample 1000 was due at 0.12 s; it is 2.1 s now.
    assert d.wait_s == 0 and d.slipped_s == pytest.approx(1.98)
    assert pacer.slips == 1 and pacer.slipped_s == pytest.approx(d.slipped_s)
    # Re-anchored: this block now, the next one a block period later (no burst).
    sample += BLOCK
    d = pacer.next(sample)
    assert d.wait_s == pytest.approx(PERIOD) and not d.catching_up and pacer.slips == 1


def test_a_machine_too_slow_slips_repeatedly_but_steps_every_block():
    clock = FakeClock(0.0)
    pacer = Pacer(BLOCK, RATE, 100.0, max_lag_s=0.5, clock=clock)   # 0.2 ms per block asked
    pacer.anchor(0)
    times, sample = run_blocks(pacer, clock, 2000, cost_s=0.001)    # 1 ms per block given
    assert sample == 2000 * BLOCK
    assert pacer.slips >= 3 and pacer.slipped_s > 1.0
    # It never sleeps while behind: the blocks follow each other at the compute cost.
    assert max(b - a for a, b in zip(times, times[1:])) == pytest.approx(0.001)


def test_pause_then_anchor_resumes_without_a_burst():
    clock = FakeClock(0.0)
    pacer = Pacer(BLOCK, RATE, 1.0, clock=clock)
    pacer.anchor(0)
    _, sample = run_blocks(pacer, clock, 3)
    clock.t += 10.0          # paused: the loop does not ask the pacer
    pacer.anchor(sample)     # resume
    d = pacer.next(sample)
    assert d.wait_s == pytest.approx(PERIOD) and pacer.slips == 0 and pacer.late_blocks == 0


def test_rate_change_reanchors_at_the_current_sample():
    clock = FakeClock(0.0)
    pacer = Pacer(BLOCK, RATE, 1.0, clock=clock)
    pacer.anchor(0)
    _, sample = run_blocks(pacer, clock, 4)
    t_change = clock.t
    pacer.set_rate(4.0, sample)
    times, _ = run_blocks(pacer, clock, 8, sample=sample)
    # 5 ms of wall time per block at 4x, from the change on.
    assert times == pytest.approx([t_change + 0.005 * (k + 1) for k in range(8)])
    assert pacer.block_wall_period == pytest.approx(0.005)


def test_flat_out_never_waits():
    clock = FakeClock()
    pacer = Pacer(BLOCK, RATE, 0.0, clock=clock)
    for k in range(100):
        d = pacer.next(k * BLOCK)
        assert d.wait_s == 0 and d.catching_up
    assert pacer.slips == 0 and pacer.block_wall_period == 0.0
    pacer.set_rate(1.0, 100 * BLOCK)
    assert pacer.next(100 * BLOCK).wait_s == pytest.approx(PERIOD)


@pytest.mark.parametrize('kwargs, message', [
    ({'real_time_factor': -1.0}, 'real_time_factor'),
    ({'real_time_factor': math.nan}, 'real_time_factor'),
    ({'real_time_factor': math.inf}, 'real_time_factor'),
    ({'max_lag_s': 0.0}, 'max_lag_s'),
])
def test_bad_settings_are_refused_with_their_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Pacer(BLOCK, RATE, **kwargs)
    with pytest.raises(ValueError, match='block_samples'):
        Pacer(0, RATE)
    pacer = Pacer(BLOCK, RATE)
    with pytest.raises(ValueError, match='real_time_factor'):
        pacer.set_rate(math.nan, 0)
    assert pacer.rtf == 1.0


@pytest.mark.parametrize('rtf', [1.0, 5.0, 100.0])
def test_slip_accounting_adds_up_to_the_wall_clock(rtf):
    # Blocks cost 1 ms, with a 0.3 s and a 1.2 s stall: rtf x wall time = sim time stepped +
    # sim time slipped + sim time behind the schedule, at every decision; and when the loop is
    # about to sleep it is at most one block behind (the block in hand).
    clock = FakeClock(0.0)
    pacer = Pacer(BLOCK, RATE, rtf, max_lag_s=0.5, clock=clock)
    pacer.anchor(BLOCK)
    sample, sleeps, slip_sum = BLOCK, 0, 0.0
    for k in range(3000):
        if k in (500, 1500):
            clock.t += 0.3 if k == 500 else 1.2
        d = pacer.next(sample)
        lhs = rtf * clock.t
        rhs = (sample - BLOCK) / RATE + pacer.slipped_s + pacer.behind_s(sample)
        assert lhs == pytest.approx(rhs, abs=1e-9), k
        slip_sum += d.slipped_s
        if d.wait_s > 0:
            assert -1e-12 <= pacer.behind_s(sample) <= PERIOD + 1e-12
            sleeps += 1
            clock.t += d.wait_s
            continue
        sample += BLOCK
        clock.t += 0.001
    assert pacer.slipped_s == pytest.approx(slip_sum)
    if rtf == 1.0:
        # Only the 1.2 s stall exceeds the 0.5 s backlog: it slips once, by the stall less
        # what was left of the block period in hand when it hit (0 to 20 ms).
        assert pacer.slips == 1 and 1.2 - PERIOD <= pacer.slipped_s <= 1.2 + 1e-9
        assert sleeps > 0
