"""QoS profiles as rosbag2 Jazzy stores them (metadata v9: enum values are strings)."""
from __future__ import annotations

from collections.abc import Iterable

import yaml

INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}


def qos_dict(history: str = 'unknown', depth: int = 0, reliability: str = 'reliable',
             durability: str = 'volatile', deadline: dict | None = None,
             lifespan: dict | None = None, liveliness: str = 'automatic',
             liveliness_lease_duration: dict | None = None,
             avoid_ros_namespace_conventions: bool = False) -> dict:
    """One offered QoS profile, keys in rosbag2's order; durations default to infinite."""
    return {
        'history': history,
        'depth': depth,
        'reliability': reliability,
        'durability': durability,
        'deadline': dict(deadline or INFINITE_DURATION),
        'lifespan': dict(lifespan or INFINITE_DURATION),
        'liveliness': liveliness,
        'liveliness_lease_duration': dict(liveliness_lease_duration or INFINITE_DURATION),
        'avoid_ros_namespace_conventions': avoid_ros_namespace_conventions,
    }


def dump_profiles(profiles: Iterable[dict]) -> str:
    """List of QoS dicts -> the YAML string stored in the channel metadata."""
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False)


def load_profiles(text: str) -> list[dict]:
    """Channel metadata YAML (v9 strings or v8 ints) -> list of dicts; '' -> []."""
    profiles = yaml.safe_load(text) if text else None
    return list(profiles) if isinstance(profiles, list) else []
