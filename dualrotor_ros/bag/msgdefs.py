"""Message definitions as rosbag2 stores them in MCAP schemas, read from the installed .msg files.

Pure file reading (no rclpy), so the offline tools work on machines without a ROS runtime. Package
share directories come from the ament index (``AMENT_PREFIX_PATH``, as in a colcon install or a
sourced ROS); in a venv where that variable is unset the index under ``sys.prefix`` is used.
"""
import functools
import json
import os
import re
import sys

SEPARATOR = '=' * 80

# Field types that are not messages (rosidl primitive types and their aliases).
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration',
))
# The type token at the start of a field line: `pkg/Type`, `Type`, `float64[3]`, `string<=10`.
FIELD_TYPE = re.compile(r'^\s*([A-Za-z][A-Za-z0-9_/]*)')


class MessageDefinitionError(LookupError):
    """A type's .msg file (or its type hash file) cannot be found in the ament index."""


def _prefixes():
    paths = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return paths + [sys.prefix]


@functools.lru_cache(maxsize=None)
def package_share_directory(package):
    """share/<package> of the first prefix whose ament resource index registers the package."""
    for prefix in _prefixes():
        marker = os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages', package)
        if os.path.exists(marker):
            return os.path.join(prefix, 'share', package)
    raise MessageDefinitionError(
        f'package {package!r} is not in the ament index (searched {", ".join(_prefixes())})')


def split_type_name(type_name):
    """'sensor_msgs/msg/PointCloud2' or 'sensor_msgs/PointCloud2' -> (package, type)."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(f'not a message type name: {type_name!r}')


def _interface_file(type_name, extension):
    package, name = split_type_name(type_name)
    path = os.path.join(package_share_directory(package), 'msg', name + extension)
    if not os.path.isfile(path):
        raise MessageDefinitionError(f'{type_name}: no {path}')
    return path


@functools.lru_cache(maxsize=None)
def msg_text(type_name):
    """Raw text of the type's .msg file, comments kept."""
    with open(_interface_file(type_name, '.msg'), encoding='utf-8') as f:
        return f.read()


def dependencies(type_name, text):
    """Message types used by the fields of `text`, as written (`pkg/Type`), sorted, each once."""
    package, _ = split_type_name(type_name)
    found = set()
    for line in text.splitlines():
        line = line.split('#', 1)[0]
        match = FIELD_TYPE.match(line)
        if not match or len(line.split()) < 2:
            continue
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


@functools.lru_cache(maxsize=None)
def schema_text(type_name):
    """The `ros2msg` schema text rosbag2 writes for `type_name`.

    Root .msg text, then every dependency once, depth first, each message's own dependencies in
    sorted order: a newline, 80 '=', 'MSG: pkg/Type', that file's text.
    """
    seen = set()

    def append(name):
        text = msg_text(name)
        for dep in dependencies(name, text):
            if dep not in seen:
                seen.add(dep)
                text += f'\n{SEPARATOR}\nMSG: {dep}\n' + append(dep)
        return text

    return append(type_name)


@functools.lru_cache(maxsize=None)
def type_hash(type_name):
    """RIHS01 type hash from share/<pkg>/msg/<Type>.json ('' when the file has none)."""
    with open(_interface_file(type_name, '.json'), encoding='utf-8') as f:
        hashes = json.load(f).get('type_hashes', [])
    return hashes[0]['hash_string'] if hashes else ''


def full_type_name(type_name):
    """'sensor_msgs/PointCloud2' -> 'sensor_msgs/msg/PointCloud2' (the name rosbag2 stores)."""
    package, name = split_type_name(type_name)
    return f'{package}/msg/{name}'
