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
def package_share_directory(package: str) -> str:
    """share/<package> of the first prefix whose ament resource index registers the package."""
    for prefix in _prefixes():
        marker = os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages', package)
        if os.path.exists(marker):
            return os.path.join(prefix, 'share', package)
    raise MessageDefinitionError(
        f'package {package!r} is not in the ament index (searched {", ".join(_prefixes())})')


def split_type_name(type_name: str) -> tuple[str, str]:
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
def msg_text(type_name: str) -> str:
    """Raw text of the type's .msg file, comments kept."""
    with open(_interface_file(type_name, '.msg'), encoding='utf-8') as f:
        return f.read()


def dependencies(type_name: str, text: str) -> list[str]:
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
def schema_text(type_name: str) -> str:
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
def type_hash(type_name: str) -> str:
    """RIHS01 type hash from share/<pkg>/msg/<Type>.json ('' when the file has none)."""
    with open(_interface_file(type_name, '.json'), encoding='utf-8') as f:
        hashes = json.load(f).get('type_hashes', [])
    return hashes[0]['hash_string'] if hashes else ''


def full_type_name(type_name: str) -> str:
    """'sensor_msgs/PointCloud2' -> 'sensor_msgs/msg/PointCloud2' (the name rosbag2 stores)."""
    package, name = split_type_name(type_name)
    return f'{package}/msg/{name}'


# -- service events ----------------------------------------------------------------------------
# rosbag2 stores a `pkg/srv/Name_Event` topic's schema as the .srv text (request `---`
# response; Jazzy's writer adds `SRV:`/`MSG:` sections), not as the Event message on the wire.
SERVICE_EVENT_SUFFIX = '_Event'
SECTION_SEPARATOR = re.compile(r'^={3,}[ \t]*$', re.M)
SRV_SPLIT = re.compile(r'^---[ \t]*$', re.M)
SECTION_NAME = re.compile(r'^\s*(MSG|SRV|IDL):\s*(\S+)\s*$', re.M)
# service_msgs/msg/ServiceEventInfo of Jazzy, for hosts without service_msgs installed.
SERVICE_EVENT_INFO = ('uint8 event_type\nbuiltin_interfaces/Time stamp\nchar[16] client_gid\n'
                      'int64 sequence_number\n')


def is_service_event_type(type_name: str) -> bool:
    parts = type_name.split('/')
    return (len(parts) == 3 and parts[1] == 'srv' and parts[2].endswith(SERVICE_EVENT_SUFFIX)
            and len(parts[2]) > len(SERVICE_EVENT_SUFFIX))


def is_service_text(text: str) -> bool:
    """True if a schema text is a .srv definition (a `---` line before any MSG section)."""
    return bool(SRV_SPLIT.search(SECTION_SEPARATOR.split(_drop_srv_header(text))[0]))


def _drop_srv_header(text):
    """Text without a leading `====`/`SRV: pkg/srv/Name` header (Jazzy's form)."""
    stripped = text.lstrip('\n')
    match = SECTION_SEPARATOR.match(stripped)
    if match:
        stripped = stripped[match.end():].lstrip('\n')
    header = SECTION_NAME.match(stripped)
    if header and header.group(1) == 'SRV':
        stripped = stripped[header.end():].lstrip('\n')
    return stripped


def service_event_definition(type_name: str, srv_text: str) -> tuple[str, str]:
    """(decoder name, ros2msg text) of the `pkg/srv/Name_Event` message for a stored .srv schema.

    The Event is `service_msgs/ServiceEventInfo info`, `Name_Request[<=1] request`,
    `Name_Response[<=1] response`. Underscores are not valid in ros2msg names, so the parts are
    named `NameEvent`, `NameRequest`, `NameResponse` (the wire bytes do not depend on names).
    """
    package, _, event = type_name.split('/')
    service = event[:-len(SERVICE_EVENT_SUFFIX)].replace('_', '')
    sections = SECTION_SEPARATOR.split(_drop_srv_header(srv_text))
    parts = SRV_SPLIT.split(sections[0], maxsplit=1)
    request, response = (parts + [''])[:2]
    present = {m.group(2) for s in sections[1:] for m in [SECTION_NAME.search(s)] if m}
    root = f'{package}/srv/{service}Event'
    text = (f'service_msgs/ServiceEventInfo info\n{package}/{service}Request[<=1] request\n'
            f'{package}/{service}Response[<=1] response\n')
    for name, body in ((f'{package}/{service}Request', request),
                       (f'{package}/{service}Response', response)):
        text += f'\n{SEPARATOR}\nMSG: {name}\n{body.strip()}\n'
    try:
        info = schema_text('service_msgs/msg/ServiceEventInfo')
    except MessageDefinitionError:
        info = SERVICE_EVENT_INFO
    text += f'\n{SEPARATOR}\nMSG: service_msgs/ServiceEventInfo\n{info}'
    for section in sections[1:]:
        if section.strip():
            text += f'\n{SEPARATOR}\n{section.strip()}\n'
    # An older writer stored the .srv text alone: installed definitions fill in what it uses.
    for dep in sorted(set(dependencies(f'{package}/msg/{service}', request + '\n' + response))):
        if dep not in present and _short(dep) not in {_short(p) for p in present}:
            try:
                text += f'\n{SEPARATOR}\nMSG: {dep}\n' + schema_text(full_type_name(dep))
            except MessageDefinitionError:
                pass   # the decoder names what is missing
    return root, text


def _short(type_name):
    package, name = split_type_name(type_name)
    return f'{package}/{name}'
