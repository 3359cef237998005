"""`replay BAG` + foxglove_server: a recording written by `dualrotor simulate` reaches a Foxglove
client whole (every block, contiguous, decoded by rosbags), on channels whose ros2msg schema is
the text stored in the bag (read back with the mcap reader)."""
import subprocess

import numpy as np
from mcap.reader import make_reader

from support.bagtools import REPO, ros_env, script
from support.foxglove import Client, ServerProcess
from support.foxglove import block_stamps, contiguous
from support.rig import RigProcess

DOMAIN = 111


def bag_schemas(directory):
    """topic -> (schema name, schema text) from the bag's MCAP file(s)."""
    out = {}
    for path in sorted(directory.glob('*.mcap')):
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            out[channel.topic] = (schema.name, schema.data.decode())
    return out


def test_replay_of_a_simulated_bag_reaches_the_client(tmp_path):
    bag = tmp_path / 'sim'
    done = subprocess.run([script('dualrotor'), 'simulate', '--scenario', 'S2', '--duration',
                           '2', '--out', str(bag), '--quiet'], cwd=REPO, capture_output=True,
                          text=True, timeout=300, env=ros_env(DOMAIN))
    assert done.returncode == 0, done.stderr
    schemas = bag_schemas(bag)
    server = ServerProcess(DOMAIN)
    replay = None
    client = None
    try:
        client = Client(server.wait_url())
        # replay waits until the server has subscribed, then 3 s more for the client.
        replay = RigProcess(DOMAIN, command='replay',
                            args=(str(bag), '--wait-for-subscribers', '--delay', '3'))
        client.wait_channels(['/displacement', '/inner/keyphasor'], timeout=30)
        for channel in list(client.channels.values()):
            name, text = schemas[channel['topic']]
            assert (channel['schemaName'], channel['schema']) == (name, text), channel['topic']
            assert channel['encoding'] == 'cdr' and channel['schemaEncoding'] == 'ros2msg'
        client.subscribe('/displacement', '/inner/keyphasor')
        n_blocks = 100   # 2 s at 50 blocks/s
        client.wait(lambda: len(client.messages.get('/displacement', [])) >= n_blocks, 60,
                    'every block of the bag')
        blocks = client.decoded('/displacement', 'sensor_msgs/msg/PointCloud2')
        stamps, _ = block_stamps(blocks)
        assert len(blocks) == n_blocks and stamps[0] == 0 and contiguous(blocks)
        assert len(client.received('/inner/keyphasor')) > 0
        samples = np.frombuffer(blocks[-1].data, dtype='<f8')
        assert np.all(np.isfinite(samples))
        assert replay.proc.wait(timeout=30) == 0, replay.output()   # played to the end
    finally:
        if client is not None:
            client.close()
        if replay is not None:
            replay.stop()
        code, log = server.stop()
        assert code == 0 and 'Traceback' not in log, log
