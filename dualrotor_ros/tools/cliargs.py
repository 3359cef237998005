"""Validators for command-line arguments, shared by every console script.

Each is an argparse ``type=`` callable: it returns the converted value or raises
``argparse.ArgumentTypeError`` with a short reason, which argparse prints as one line naming the
argument (``error: argument --publish-rate: must be a finite number > 0, got 'nan'``) and exit
code 2. Nothing here imports ROS, numpy or the model, so a parser stays cheap to build.

    ap.add_argument('--duration', type=positive_float(high=1e6, unit='s'))
    ap.add_argument('--jobs', type=int_in_range(1, 1024))
    ap.add_argument('bag', type=existing_path)
    ap.add_argument('--out', type=writable_dir)
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from typing import Any

__all__ = [
    'YamlFileError', 'load_yaml_file',
    'existing_file', 'existing_path', 'finite_float', 'float_in_range', 'int_in_range',
    'non_negative_float', 'positive_float', 'positive_int', 'writable_dir', 'writable_file',
]


def _fail(reason, text):
    raise argparse.ArgumentTypeError(f'{reason}, got {text!r}')


def _interval(low, high, low_open, high_open, unit):
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high:g}")
    text = ' and '.join(parts)
    return f'{text} {unit}'.rstrip() if text else ''


def float_in_range(low: float | None = None, high: float | None = None, *,
                   low_open: bool = False, high_open: bool = False,
                   unit: str = '') -> Callable[[str], float]:
    """A finite float inside [low, high] (either end open or absent)."""
    bounds = _interval(low, high, low_open, high_open, unit)
    reason = 'must be a finite number' + (f' {bounds}' if bounds else '')
    if unit and not bounds:
        reason += f' in {unit}'

    def convert(text):
        try:
            value = float(text)
        except (TypeError, ValueError):
            _fail(reason, text)
        if not math.isfinite(value):
            _fail(reason, text)
        if low is not None and (value < low or (low_open and value == low)):
            _fail(reason, text)
        if high is not None and (value > high or (high_open and value == high)):
            _fail(reason, text)
        return value
    convert.__name__ = 'number'
    return convert


def finite_float(text: str) -> float:
    """Any finite float."""
    return float_in_range()(text)


def positive_float(high: float | None = None, *, unit: str = '') -> Callable[[str], float]:
    """A finite float > 0 (and <= high when given): durations, rates, periods."""
    return float_in_range(0.0, high, low_open=True, unit=unit)


def non_negative_float(high: float | None = None, *,
                       unit: str = '') -> Callable[[str], float]:
    """A finite float >= 0 (and <= high when given): offsets, start times, thresholds."""
    return float_in_range(0.0, high, unit=unit)


def int_in_range(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """A whole number inside [low, high] (either end absent); '3.0' and '1e3' are refused."""
    bounds = _interval(low, high, False, False, '')
    reason = 'must be a whole number' + (f' {bounds}' if bounds else '')

    def convert(text):
        try:
            value = int(str(text).strip(), 10)
        except (TypeError, ValueError):
            _fail(reason, text)
        if (low is not None and value < low) or (high is not None and value > high):
            _fail(reason, text)
        return value
    convert.__name__ = 'whole number'
    return convert


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    return int_in_range(1)(text)


def _name(text):
    if not isinstance(text, str) or not text or '\0' in text:
        _fail('must be a path', text)
    return text


def existing_path(text: str) -> str:
    """A file or directory that exists and can be read (a bag may be either)."""
    path = _name(text)
    if not os.path.exists(path):
        raise argparse.ArgumentTypeError(f'{path}: no such file or directory')
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f'{path}: permission denied (not readable)')
    return path


def existing_file(text: str) -> str:
    """A regular file that exists and can be read."""
    path = existing_path(text)
    if os.path.isdir(path):
        raise argparse.ArgumentTypeError(f'{path}: is a directory, expected a file')
    return path


def _nearest_existing(path):
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        up = os.path.dirname(parent)
        if up == parent:
            break
        parent = up
    return parent


def _can_write_in(directory):
    """Try it: permission bits say nothing for root or on a read-only mount."""
    try:
        with tempfile.TemporaryFile(dir=directory):
            return True
    except OSError:
        return False


def writable_dir(text: str) -> str:
    """A directory that exists and is writable, or one that can be created under a writable
    parent (only a probe file is made, and removed at once)."""
    path = _name(text)
    if os.path.exists(path):
        if not os.path.isdir(path):
            raise argparse.ArgumentTypeError(f'{path}: exists and is not a directory')
        if not _can_write_in(path):
            raise argparse.ArgumentTypeError(f'{path}: permission denied (not writable)')
        return path
    parent = _nearest_existing(path)
    if not os.path.isdir(parent):
        raise argparse.ArgumentTypeError(f'{path}: cannot be created, {parent} is not a directory')
    if not _can_write_in(parent):
        raise argparse.ArgumentTypeError(f'{path}: cannot be created, {parent} is not writable')
    return path


def writable_file(text: str) -> str:
    """A file path whose directory exists (or can be created) and is writable."""
    path = _name(text)
    if os.path.isdir(path):
        raise argparse.ArgumentTypeError(f'{path}: is a directory, expected a file')
    writable_dir(os.path.dirname(os.path.abspath(path)))
    return path


class YamlFileError(ValueError):
    """A YAML file named on the command line that cannot be read; the message is one line."""


def load_yaml_file(path: str, label: str) -> Any:
    """The parsed content of a YAML file given as option `label` (e.g. '--profile')."""
    import yaml     # here: building a parser stays cheap
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except OSError as exc:
        raise YamlFileError(f'{label} {path}: {exc.strerror}') from None
    except UnicodeDecodeError:
        raise YamlFileError(f'{label} {path}: not a text file (not UTF-8), expected YAML') from None
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' (line {where.line + 1})' if where is not None else ''
        raise YamlFileError(f'{label} {path}: not valid YAML{at}') from None
