"""The rclpy side of the bag tools, shared by recorder and replay: message classes by type name,
and rclpy QoS <-> the QoS dicts rosbag2 stores (dualrotor_ros.bag.qos). Mirrors rosbag2's rules:
record what publishers offer, subscribe to what all of them can serve, play back with what the
recording publishers offered."""
from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from dualrotor_ros.bag.qos import INFINITE_DURATION, qos_dict
from dualrotor_ros.contract.units import NS_PER_S


SERVICE_PARTS = ('_Event', '_Request', '_Response')


def message_class(type_name: str) -> type:
    """'sensor_msgs/msg/PointCloud2' (or 'sensor_msgs/PointCloud2', as old bags store it), or a
    service event type 'pkg/srv/Name_Event' -> the rclpy message class (ImportError if unknown)."""
    try:
        parts = type_name.split('/')
        package, kind, name = (parts[0], 'msg', parts[1]) if len(parts) == 2 else parts
        module = importlib.import_module(f'{package}.{kind}')
        if kind == 'srv' and name.endswith(SERVICE_PARTS):   # Name_Event -> Name.Event
            base, part = name.rsplit('_', 1)
            return getattr(getattr(module, base), part)
        return getattr(module, name)
    except (ValueError, AttributeError, ModuleNotFoundError) as exc:
        raise ImportError(f'message type {type_name!r} is not installed') from exc


_INFINITE_NS = INFINITE_DURATION['sec'] * NS_PER_S + INFINITE_DURATION['nsec']


def _duration_dict(duration):
    ns = min(duration.nanoseconds, _INFINITE_NS)
    return {'sec': ns // NS_PER_S, 'nsec': ns % NS_PER_S}


# What the DDS implementations called infinite in Foxy bags (rosbag2 reads them as infinite).
_FOXY_INFINITE = {(0x7FFFFFFFFFFFFFFF // NS_PER_S, 0x7FFFFFFFFFFFFFFF % NS_PER_S),
                  (0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}


def _duration(value):
    if not isinstance(value, dict):
        return Duration(nanoseconds=_INFINITE_NS)
    try:
        sec, nsec = int(value.get('sec', 0)), int(value.get('nsec', 0))
    except (TypeError, ValueError):
        return Duration(nanoseconds=_INFINITE_NS)
    if (sec, nsec) in _FOXY_INFINITE:
        return Duration(nanoseconds=_INFINITE_NS)
    return Duration(nanoseconds=min(max(sec * NS_PER_S + nsec, 0), _INFINITE_NS))


def profile_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """rclpy QoSProfile (as discovery reports it) -> rosbag2 v9 QoS dict (string enums)."""
    return qos_dict(
        history=profile.history.name.lower(), depth=profile.depth,
        reliability=profile.reliability.name.lower(), durability=profile.durability.name.lower(),
        deadline=_duration_dict(profile.deadline), lifespan=_duration_dict(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=_duration_dict(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def _policy(enum, value, default):
    """A v9 string ('reliable') or v8 int enum value -> the rclpy enum member."""
    try:
        member = enum[value.upper()] if isinstance(value, str) else enum(int(value))
    except (KeyError, ValueError, TypeError):
        return default
    return default if member.name in ('UNKNOWN', 'SYSTEM_DEFAULT') else member


def subscription_qos(offered: Sequence[Mapping[str, Any]], depth: int) -> QoSProfile:
    """QoS that matches every offer (rosbag2's adaptation): reliable if all publishers offer
    reliable, transient_local if all offer it, otherwise best effort / volatile."""
    def all_offer(key, value):
        return bool(offered) and all(str(o.get(key)).lower() == value for o in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all_offer('reliability', 'reliable')
        or not offered else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if all_offer('durability', 'transient_local')
        else DurabilityPolicy.VOLATILE)


def publisher_qos(offered: Sequence[Mapping[str, Any]], depth: int) -> QoSProfile:
    """Playback QoS from the recorded offers (rosbag2's player: the first offer, or defaults
    reliable/volatile when none is recorded); history keep_last `depth` since discovery
    reports history unknown."""
    first = offered[0] if offered else {}
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=_policy(ReliabilityPolicy, first.get('reliability'),
                            ReliabilityPolicy.RELIABLE),
        durability=_policy(DurabilityPolicy, first.get('durability'), DurabilityPolicy.VOLATILE),
        liveliness=_policy(LivelinessPolicy, first.get('liveliness'), LivelinessPolicy.AUTOMATIC),
        deadline=_duration(first.get('deadline')), lifespan=_duration(first.get('lifespan')),
        liveliness_lease_duration=_duration(first.get('liveliness_lease_duration')))


def type_hash_text(type_hash: Any) -> str:
    """rclpy TypeHash -> 'RIHS01_<hex>' ('' when unset)."""
    if type_hash is None or getattr(type_hash, 'version', -1) < 0:
        return ''
    return f'RIHS{type_hash.version:02d}_{bytes(type_hash.value).hex()}'
