"""CDR serialisation without rclpy, for writing bags offline (`dualrotor simulate`).

Encoders are mcap_ros2's dynamic serialisers built from the same schema text the bag stores. The
bytes equal rclpy's `serialize_message` for the same content except in CDR alignment padding:
Fast CDR leaves padding bytes uninitialised (they vary between calls) and pads after an empty
trailing float64 sequence, where this writes zeros and no trailing pad. Both decode to the same
message either way (tests/bag/test_bag_cdr.py checks this per type).

Messages are plain dicts (nested dicts for sub-messages, lists for arrays); `uint8[]` fields such
as PointCloud2.data take `bytes`: the fast path, one copy instead of element by element (a list
of ints is two orders of magnitude slower for a rig block).
"""
import functools
from collections.abc import Callable

from .. import compat
from . import msgdefs
from .errors import BagError


@functools.lru_cache(maxsize=None)
def encoder(type_name: str) -> Callable[[dict], bytes]:
    """The encoder function for a type ('sensor_msgs/msg/PointCloud2'), built once."""
    full_name = msgdefs.full_type_name(type_name)
    try:
        return compat.cdr_encoders(full_name, msgdefs.schema_text(full_name))[full_name]
    except compat.CompatError as exc:
        raise BagError(f'cannot serialise {full_name}: {exc}') from None


def encode(type_name: str, message: dict) -> bytes:
    """Serialise `message` (a dict) of `type_name` to CDR bytes with encapsulation header."""
    return encoder(type_name)(message)
