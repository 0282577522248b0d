"""The codec layer: rosbag2 MCAP bags read and written without rosbag2 (reader, writer, block)
and the CDR of the fixed-layout messages (cdr).

The fixed-layout messages are decoded in bulk with NumPy; others are decoded one by one by
rclpy, with their classes found by type name (typesupport).
Guides: doc/offline.md, doc/inputs.md (files).
"""

from .block import BagMessage
from .errors import BagError
from .reader import BagReader, TopicInfo, open_bag
from .typesupport import message_class, message_definition, normalize_type_name, type_name_of
from .writer import BagWriter

__all__ = [
    "BagError",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "TopicInfo",
    "message_class",
    "message_definition",
    "normalize_type_name",
    "open_bag",
    "type_name_of",
]
