"""`dualrotor bag info|recover`: the bag tools. Bad input gives a one-line error, exit code 1."""
import argparse
import sys
from typing import NoReturn

from . import info, recover
from .errors import BagError


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse with its usage errors on one line (`prog: error: argument --x: ...`), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: error: {message} (see --help)\n')


def _parser():
    parser = OneLineArgumentParser(prog='dualrotor bag', description=__doc__)
    sub = parser.add_subparsers(dest='command', required=True)
    p_info = sub.add_parser('info', help='print what `ros2 bag info` prints and validate the bag')
    p_info.add_argument('path', help='bag directory or .mcap file')
    p_info.add_argument('--no-check', action='store_true',
                        help='skip the full scan (CRCs, index, statistics)')
    p_info.add_argument('--strict', action='store_true',
                        help='count warnings (files that read but deviate from what a writer '
                             'should do) as errors: exit 1')
    p_rec = sub.add_parser('recover', help='salvage a bag whose recorder was killed')
    p_rec.add_argument('path', help='bag directory or .mcap file')
    p_rec.add_argument('--out', help='output bag directory (default: <path>_recovered)')
    p_rec.add_argument('--compression', default='zstd', choices=('zstd', 'lz4', 'none'))
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == 'info':
            return info.main(args.path, check=not args.no_check, strict=args.strict)
        return recover.main(args.path, args.out, args.compression)
    except BagError as exc:
        print(f'dualrotor bag {args.command}: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
