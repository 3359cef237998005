"""replay in its own process into a subscriber in another: same messages, same order (per topic
exactly, across topics exactly in publication order), original timing at rate 1 (within a
few ms), /clock follows; rate and start offset; --loop plays the bag again; --topics selects."""
import bisect
import json
import signal
import statistics
import subprocess
import sys

from support.bagtools import REPO, ros_env, script, write_test_bag
from support.domains import DOMAINS

CLOCK_DOMAIN, RATE_DOMAIN, LOOP_DOMAIN, TOPICS_DOMAIN = DOMAINS['test_replay']

BLOCKS = 100   # 2 s of bag time: a block every 20 ms, a keyphasor 10 ms after each
BAG_START = 1_700_000_000_000_000_000


def expected_messages(first_block=0):
    out = []
    for i in range(first_block, BLOCKS):
        out += [['/displacement', i, BAG_START + i * 20_000_000],
                ['/inner/keyphasor', i, BAG_START + i * 20_000_000 + 10_000_000]]
    return out


def start_subscriber(summary, expect, env, clock=False):
    subscriber = subprocess.Popen(
        [sys.executable, f'{REPO}/tests/support/bagtools.py', 'subscribe', '--expect', str(expect),
         '--summary', str(summary)] + (['--clock'] if clock else []),
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert subscriber.stdout.readline().strip() == 'ready'
    return subscriber


def replay_into_subscriber(tmp_path, domain_id, replay_args, expect):
    bag = tmp_path / 'bag'
    write_test_bag(str(bag), BLOCKS, keyphasor_reliability='reliable')
    env = ros_env(domain_id)
    summary = tmp_path / 'received.json'
    subscriber = start_subscriber(summary, expect, env, clock='--clock' in replay_args)
    try:
        replay = subprocess.run([script('replay'), str(bag), '--wait-for-subscribers',
                                 '--delay', '0.5'] + replay_args,
                                env=env, capture_output=True, text=True, timeout=60)
        assert replay.returncode == 0, replay.stderr
        subscriber.communicate(timeout=60)
    finally:
        if subscriber.poll() is None:
            subscriber.kill()
    return json.loads(summary.read_text())


def displaced(received, expected):
    """How many received messages must be taken out to leave the rest in bag order across
    topics (length minus the longest subsequence in bag order)."""
    position = {(e[0], e[1]): k for k, e in enumerate(expected)}
    tails = []
    for r in received:
        k = position[(r[0], r[1])]
        at = bisect.bisect_left(tails, k)
        tails[at:at + 1] = [k]
    return len(received) - len(tails)


def assert_same_messages(received, expected):
    """Every message once, in order on each topic as received, and published in bag order
    across topics: ordered by the writers' source timestamps, no message is displaced (the
    receiving executor may take two messages that arrived together in either order, which is
    not the replay's doing and is not what this checks)."""
    for topic in ('/displacement', '/inner/keyphasor'):
        assert [r[1] for r in received if r[0] == topic] == \
            [e[1] for e in expected if e[0] == topic], topic
    published = sorted(received, key=lambda r: r[3])
    assert displaced(published, expected) == 0, [r[:2] for r in published]


def test_the_displaced_count_sees_a_wrong_merge():
    expected = expected_messages()
    assert displaced(expected, expected) == 0
    by_topic = sorted(expected, key=lambda e: e[0])            # one topic, then the other
    assert displaced(by_topic, expected) == BLOCKS - 1   # the last keyphasor stays in order
    swapped = [expected[k ^ 1] for k in range(len(expected))]  # each pair the wrong way round
    assert displaced(swapped, expected) == BLOCKS
    late = expected[1:4] + expected[:1] + expected[4:]         # one delivery late
    assert displaced(late, expected) == 1


def assert_on_schedule(errors_ms):
    """Messages go out at their bag time: the typical error is a few ms (a replay that played as
    fast as it can, or drifted, would be off by up to the whole bag span). Single deliveries may
    be late by a scheduler slice on a loaded machine; strict latency is a benchmark's job."""
    size = sorted(abs(e) for e in errors_ms)
    assert size[len(size) // 2] < 3.0 and size[int(0.9 * len(size))] < 15.0, errors_ms
    assert size[-1] < 100.0, errors_ms


def timing_errors_ms(received, expected, rate=1.0):
    """Publish time minus scheduled time (bag time / rate), relative to the median offset. The
    publish time is the replay's own DDS source timestamp: what replay schedules, without the
    receiving executor's delays, which on a loaded host are the subscriber's, not replay's."""
    scheduled = {(e[0], e[1]): e[2] for e in expected}
    offsets = [(r[3] - scheduled[(r[0], r[1])] / rate) for r in received]
    median = statistics.median(offsets)
    return [(o - median) / 1e6 for o in offsets]


def test_replay_same_messages_order_and_timing_with_clock(tmp_path):
    got = replay_into_subscriber(tmp_path, CLOCK_DOMAIN, ['--clock', '100'], 2 * BLOCKS)
    expected = expected_messages()
    assert_same_messages(got['received'], expected)
    errors = timing_errors_ms(got['received'], expected)
    assert_on_schedule(errors)
    # inter-message intervals (10 ms in the bag) reproduced within a few ms
    published = sorted(r[3] for r in got['received'])
    intervals = [(b - a) / 1e6 for a, b in zip(published, published[1:])]
    assert abs(statistics.mean(intervals) - 10.0) < 0.5
    # /clock: bag time, monotonic, ~100 Hz over the 2 s; a use_sim_time node follows it
    clocks = got['clock']
    assert clocks == sorted(clocks) and len(clocks) >= 150
    assert BAG_START <= clocks[0] and clocks[-1] <= BAG_START + BLOCKS * 20_000_000
    block_times = [e[2] for e in expected if e[0] == '/displacement']
    lags_ms = [(t - c) / 1e6 for t, c in zip(block_times, got['node_clock'])]
    # typically the last tick at or before the block (0-10 ms); under load a block may arrive
    # after later ticks (negative) or late: bounded, not strict (timing is a benchmark's job)
    assert -1.0 <= statistics.median(lags_ms) < 15.0, lags_ms
    assert all(-100.0 <= lag < 100.0 for lag in lags_ms), lags_ms


def test_replay_rate_and_start_offset(tmp_path):
    # skip the first second of the bag, play the rest twice as fast: 50 blocks in ~0.5 s
    got = replay_into_subscriber(tmp_path, RATE_DOMAIN, ['--rate', '2', '--start-offset', '1.0'],
                                 BLOCKS)
    expected = expected_messages(first_block=50)
    assert_same_messages(got['received'], expected)
    errors = timing_errors_ms(got['received'], expected, rate=2.0)
    assert_on_schedule(errors)
    published = sorted(r[3] for r in got['received'])
    span_s = (published[-1] - published[0]) / 1e9
    assert abs(span_s - 0.995 / 2) < 0.03


def test_replay_loop_plays_the_bag_again_until_stopped(tmp_path):
    bag = tmp_path / 'bag'
    write_test_bag(str(bag), BLOCKS, keyphasor_reliability='reliable')
    env = ros_env(LOOP_DOMAIN)
    summary = tmp_path / 'received.json'
    # two passes and half a third: a count of 4 * BLOCKS can be reached by the third pass's
    # first block before the second pass's last keyphasor arrives
    subscriber = start_subscriber(summary, 5 * BLOCKS, env)
    replay = subprocess.Popen([script('replay'), str(bag), '--loop', '--wait-for-subscribers',
                               '--delay', '0.5'], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        subscriber.communicate(timeout=60)
        replay.send_signal(signal.SIGINT)
        _, stderr = replay.communicate(timeout=30)
    finally:
        for process in (subscriber, replay):
            if process.poll() is None:
                process.kill()
    assert replay.returncode == 0, stderr
    assert 'Traceback' not in stderr and '(stopped)' in stderr
    received = json.loads(summary.read_text())['received']
    assert len(received) >= 5 * BLOCKS
    # Each topic's pass is its own run of BLOCKS messages: the first pass's last keyphasor may
    # arrive after the second pass's first block (the same reordering assert_same_messages
    # bounds within a pass), so the passes are not a cut of the arrival list at a count.
    passes, seen = ([], [], []), {}
    for r in received:
        n = seen.get(r[0], 0)
        seen[r[0]] = n + 1
        passes[min(n // BLOCKS, 2)].append(r)
    first, second = passes[0], passes[1]
    assert all(seen[topic] >= 2 * BLOCKS for topic in ('/displacement', '/inner/keyphasor')), seen
    assert_same_messages(first, expected_messages())
    assert_same_messages(second, expected_messages())
    # the second pass starts right after the first one's last message (1.99 s into the bag);
    # 0.2 s: two of the worst single deliveries assert_on_schedule allows
    gap_s = (min(r[3] for r in second) - min(r[3] for r in first)) / 1e9
    assert abs(gap_s - 1.99) < 0.2, gap_s


def test_replay_topics_plays_only_the_selected_topic(tmp_path):
    got = replay_into_subscriber(tmp_path, TOPICS_DOMAIN, ['--topics', '/inner/keyphasor'],
                                 BLOCKS)
    assert {r[0] for r in got['received']} == {'/inner/keyphasor'}
    assert [r[1] for r in got['received']] == list(range(BLOCKS))
    expected = [e for e in expected_messages() if e[0] == '/inner/keyphasor']
    assert_on_schedule(timing_errors_ms(got['received'], expected))
