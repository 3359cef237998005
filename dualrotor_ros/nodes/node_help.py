"""`-h/--help` for ROS node console scripts: print the module's help and start nothing.

Pure Python (rclpy's remove_ros_args would already parse --params-file and raise on a bad one).
"""
from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from dualrotor_ros.nodes.lifecycle import ros_arguments


def plain_arguments(argv: Sequence[str]) -> list[str]:
    """argv[1:] without the --ros-args ... [--] sections."""
    inner = ros_arguments(argv)
    out = [a for a in argv[1:] if a not in ('--ros-args', '--')]
    for arg in inner:
        out.remove(arg)
    return out


def print_help_if_asked(argv: Sequence[str], text: str) -> bool:
    """True (after printing text to stdout) when -h/--help is among the plain arguments."""
    if not any(a in ('-h', '--help') for a in plain_arguments(argv)):
        return False
    try:
        print(text.rstrip('\n'), flush=True)
    except BrokenPipeError:       # `vibration --help | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return True
