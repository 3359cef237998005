"""Bad input to open_bag, `dualrotor bag info` and `replay`: a clear error naming the file and
the problem, exit code 1, no traceback, no hang."""
import os
import subprocess
import sys

import pytest
from support.bagtools import REPO, ros_env, script, write_test_bag
from dualrotor_ros.bag import BagError
from dualrotor_ros.bag.reader import open_bag

DOMAIN_ID = 44


@pytest.fixture(scope='module')
def good_file(tmp_path_factory):
    writer = write_test_bag(str(tmp_path_factory.mktemp('good') / 'bag'), 60,
                            chunk_size=64 * 1024)
    return writer.files[0]


def make_bad(kind, good_file, directory):
    data = open(good_file, 'rb').read()
    path = directory / f'{kind}.mcap'
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'non_mcap':
        path.write_text('rosbag2_bagfile_information:\n  not: a bag\n')
    elif kind == 'truncated':
        path.write_bytes(data[:len(data) // 2])
    elif kind == 'corrupted':   # one flipped byte inside the first chunk's payload
        damaged = bytearray(data)
        damaged[len(data) // 4] ^= 0xFF
        path.write_bytes(bytes(damaged))
    elif kind == 'missing':
        pass
    elif kind == 'bad_metadata':
        path = directory / 'bagdir'
        path.mkdir()
        (path / 'bagdir_0.mcap').write_bytes(data)
        (path / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    return path


PROBLEMS = {
    'empty': 'empty file',
    'non_mcap': 'not an mcap file',
    'truncated': 'truncated',
    'corrupted': 'crc validation failed',
    'missing': 'no such file',
    'bad_metadata': 'not valid yaml',
}


def read_all(path):
    bag = open_bag(str(path))
    return sum(1 for _ in bag.messages())


@pytest.mark.parametrize('kind', sorted(PROBLEMS))
def test_open_bag_raises_bag_error_naming_file_and_problem(kind, good_file, tmp_path):
    path = make_bad(kind, good_file, tmp_path)
    with pytest.raises(BagError) as info:
        read_all(path)
    text = str(info.value)
    assert os.path.basename(path) in text and PROBLEMS[kind] in text.lower(), text


def run(argv, domain_id=DOMAIN_ID, timeout=30):
    return subprocess.run(argv, env=ros_env(domain_id), capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


@pytest.mark.parametrize('kind', sorted(PROBLEMS))
def test_bag_info_fails_cleanly(kind, good_file, tmp_path):
    path = make_bad(kind, good_file, tmp_path)
    result = run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'info', str(path)])
    assert result.returncode == 1, result
    assert 'Traceback' not in result.stderr
    assert str(path.name) in result.stderr and PROBLEMS[kind] in result.stderr.lower(), \
        result.stderr


@pytest.mark.parametrize('kind', ['empty', 'non_mcap', 'truncated', 'corrupted', 'missing'])
def test_replay_fails_cleanly(kind, good_file, tmp_path):
    path = make_bad(kind, good_file, tmp_path)
    result = run([script('replay'), str(path)])
    assert result.returncode == 1, result
    assert 'Traceback' not in result.stderr
    assert str(path.name) in result.stderr and PROBLEMS[kind] in result.stderr.lower(), \
        result.stderr


def test_good_file_is_valid_for_info(good_file):
    result = run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'info', good_file])
    assert result.returncode == 0, result.stderr
    assert 'Valid: CRCs, chunk index and statistics' in result.stdout


def _one_line_error(result, command):
    assert 'Traceback' not in result.stderr
    assert result.stderr.count('\n') == 1, result.stderr
    assert result.stderr.startswith(f'dualrotor bag {command}: error: ')


@pytest.mark.parametrize('kind', ['empty', 'non_mcap', 'missing', 'header_only'])
def test_recover_with_nothing_to_recover_is_an_error(kind, good_file, tmp_path):
    if kind == 'header_only':   # MCAP magic and header, then cut inside the first record
        path = tmp_path / 'header_only.mcap'
        path.write_bytes(open(good_file, 'rb').read()[:40])
    else:
        path = make_bad(kind, good_file, tmp_path)
    out = tmp_path / 'recovered'
    result = run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'recover', str(path),
                  '--out', str(out)])
    assert result.returncode == 1, result
    _one_line_error(result, 'recover')
    assert str(path) in result.stderr
    assert {'empty': 'empty file', 'non_mcap': 'not an MCAP file', 'missing': 'no such file',
            'header_only': 'nothing recovered'}[kind] in result.stderr
    assert not out.exists()   # no empty bag left behind


def test_recover_into_unwritable_output(good_file, tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    result = run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'recover', good_file,
                  '--out', str(blocker / 'out')])
    assert result.returncode == 1
    _one_line_error(result, 'recover')
    assert 'cannot create output directory' in result.stderr


@pytest.mark.parametrize('args', [['info'], ['recover'], ['info', 'x', '--bogus'],
                                  ['recover', 'x', '--compression', 'bz2'], ['frobnicate']])
def test_bad_arguments_one_line(args):
    result = run([sys.executable, '-m', 'dualrotor_ros', 'bag', *args])
    assert result.returncode == 2
    assert 'Traceback' not in result.stderr and result.stderr.count('\n') == 1, result.stderr
