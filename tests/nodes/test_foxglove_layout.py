"""The shipped Foxglove layout refers only to what the rig and foxglove_server provide: every
topic of a message path is forwarded by default, and every field path resolves to a numeric
field (plots) in the installed .msg definitions, array indices only on arrays."""
import json
import os
import re

import pytest

from support.bagtools import REPO
from dualrotor_ros.contract import topics as T
from dualrotor_ros.bag import msgdefs
from dualrotor_ros.nodes.vibration import stations

LAYOUT = os.path.join(REPO, 'docs', 'foxglove', 'dualrotor_layout.json')
# README "Default probes"
PROBES = ['inner_disk_x', 'inner_disk_y', 'outer_rotor_x', 'outer_rotor_y', 'pedestal_1_x',
          'pedestal_1_y', 'pedestal_2_x', 'pedestal_2_y', 'pedestal_4_x', 'pedestal_4_y']
NUMERIC = {'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
           'int64', 'uint64', 'byte', 'bool'}
SEGMENT = re.compile(r'^(\w+)(\[[^\]]*\])?$')


def topic_types():
    out = {'/' + t.lstrip('/'): type_name for t, type_name in T.TYPES.items()}
    out.update({f'/{T.ORBIT_NAMESPACE}/{s}': 'geometry_msgs/msg/PolygonStamped'
                for s in stations(PROBES)})
    return out


def fields(type_name):
    """{field name: (type, is_array)} of a message type, from its .msg file."""
    package, _ = msgdefs.split_type_name(type_name)
    out = {}
    for line in msgdefs.msg_text(type_name).splitlines():
        words = line.split('#', 1)[0].split()
        if len(words) < 2 or '=' in line.split('#', 1)[0]:
            continue   # blank, comment or constant
        field_type, name = words[0], words[1]
        is_array = '[' in field_type
        base = field_type.split('[')[0].split('<')[0]
        if base not in NUMERIC | {'string', 'wstring'}:
            base = {'Header': 'std_msgs/Header'}.get(base, base)
            base = base if '/' in base else f'{package}/{base}'
        out[name] = (base, is_array)
    return out


def resolve(path, types):
    """(leaf type, whether the path slices an array: many values per message), or
    AssertionError."""
    topic = max((t for t in types if path == t or path.startswith(t + '.')), key=len,
                default=None)
    assert topic is not None, f'{path}: no forwarded topic'
    type_name, sliced = types[topic], False
    for segment in path[len(topic) + 1:].split('.'):
        if segment.startswith('@'):
            continue   # a math modifier (@degrees)
        match = SEGMENT.match(segment)
        assert match, f'{path}: cannot parse {segment!r}'
        table = fields(type_name)
        assert match.group(1) in table, f'{path}: {type_name} has no field {match.group(1)!r}'
        type_name, is_array = table[match.group(1)]
        assert not match.group(2) or is_array, f'{path}: {segment} indexes a non-array'
        sliced = sliced or (is_array and match.group(2) in (None, '[:]'))
    return type_name, sliced


def layout_paths():
    with open(LAYOUT) as f:
        layout = json.load(f)
    plots, topics = [], []
    for panel, config in layout['configById'].items():
        if panel.startswith('Plot!'):
            plots += [p['value'] for p in config['paths']]
            if config.get('xAxisPath'):
                plots.append(config['xAxisPath']['value'])
            assert config['xAxisVal'] in ('timestamp', 'index', 'custom', 'currentCustom')
        elif 'topicPath' in config:
            topics.append(config['topicPath'])
        elif 'topicName' in config:
            topics.append(config['topicName'])
    return layout, plots, topics


def test_layout_paths_resolve_to_numeric_fields_of_forwarded_topics():
    layout, plots, topics = layout_paths()
    types = topic_types()
    assert len(plots) > 20
    for path in plots:
        leaf, _ = resolve(path, types)
        assert leaf in NUMERIC, f'{path}: {leaf} does not plot'
    for topic in topics:
        assert topic in types, topic
    # Every panel placed in the mosaic exists, and every configured panel is placed.
    placed = re.findall(r'"(\w+![\w]+)"', json.dumps(layout['layout']))
    assert sorted(placed) == sorted(layout['configById'])


@pytest.mark.parametrize('station', ['inner_disk', 'outer_rotor'])
def test_orbit_panels_plot_y_against_x_of_one_current_message(station):
    with open(LAYOUT) as f:
        config = next(c for c in json.load(f)['configById'].values()
                      if c.get('xAxisPath', {}).get('value', '').startswith(f'/orbit/{station}.'))
    types = topic_types()
    assert config['xAxisVal'] == 'currentCustom'
    x = config['xAxisPath']['value']
    (y,) = [p['value'] for p in config['paths']]
    assert resolve(x, types) == ('float32', True) and resolve(y, types) == ('float32', True)
    assert x.endswith('points[:].x') and y == x[:-1] + 'y'
