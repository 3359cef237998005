"""dualrotor_ros.tools.cliargs: each validator accepts what it should and refuses the rest with one
error line that names the argument (argparse's exit code 2)."""
import argparse
import os

import pytest

from dualrotor_ros.tools import cliargs


def parser():
    ap = argparse.ArgumentParser(prog='tool')
    ap.add_argument('--rate', type=cliargs.positive_float(high=1e4, unit='Hz'))
    ap.add_argument('--offset', type=cliargs.non_negative_float(unit='s'))
    ap.add_argument('--gain', type=cliargs.finite_float)
    ap.add_argument('--beta', type=cliargs.float_in_range(0.0, 1.0, high_open=True))
    ap.add_argument('--jobs', type=cliargs.int_in_range(1, 64))
    ap.add_argument('--count', type=cliargs.positive_int)
    ap.add_argument('--bag', type=cliargs.existing_path)
    ap.add_argument('--profile', type=cliargs.existing_file)
    ap.add_argument('--out', type=cliargs.writable_dir)
    ap.add_argument('--json', type=cliargs.writable_file)
    return ap


def test_good_values_convert(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('a: 1\n')
    args = parser().parse_args(['--rate', '50', '--offset', '0', '--gain', '-2.5', '--beta', '0',
                                '--jobs', '64', '--count', '1', '--bag', str(tmp_path),
                                '--profile', str(f), '--out', str(tmp_path / 'new' / 'dir'),
                                '--json', str(tmp_path / 'x.json')])
    assert (args.rate, args.offset, args.gain, args.beta, args.jobs, args.count) == (
        50.0, 0.0, -2.5, 0.0, 64, 1)
    assert not os.path.exists(tmp_path / 'new')     # checking creates nothing


@pytest.mark.parametrize('option, value', [
    ('--rate', 'nan'), ('--rate', 'inf'), ('--rate', '0'), ('--rate', '-1'), ('--rate', '1e300'),
    ('--rate', 'fast'), ('--offset', '-1'), ('--offset', 'nan'), ('--gain', 'inf'),
    ('--gain', '-inf'), ('--beta', '1'), ('--beta', '-0.1'), ('--jobs', '0'), ('--jobs', '65'),
    ('--jobs', '2.5'), ('--jobs', '1e3'), ('--jobs', 'many'), ('--count', '0'),
    ('--bag', '{tmp}/missing.mcap'), ('--profile', '{tmp}'), ('--profile', '{tmp}/none.yaml'),
    ('--out', '/proc/dualrotor_cliargs/out'), ('--out', '{tmp}/file/sub'),
    ('--out', '{tmp}/file'), ('--json', '{tmp}'), ('--json', '/proc/dualrotor_cliargs.json'),
])
def test_bad_values_give_one_line_naming_the_argument(option, value, tmp_path, capsys):
    (tmp_path / 'file').write_text('not a directory')
    with pytest.raises(SystemExit) as exc:
        parser().parse_args([option, value.format(tmp=tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if 'error:' in line]
    assert len(errors) == 1 and f'argument {option}:' in errors[0], err
    assert 'Traceback' not in '\n'.join(err)
