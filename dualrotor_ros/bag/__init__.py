"""The project's log format: rosbag2 (Jazzy) bag directories of MCAP files, without rclpy.

`writer.BagWriter` writes them, `reader.open_bag` reads them (analysis, replay, `bag info`),
`cdr.encode` serialises messages for the offline simulator, `info`/`recover` are the bag tools.
"""
from .errors import BagError

__all__ = ['BagError']
