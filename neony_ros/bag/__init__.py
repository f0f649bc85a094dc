"""rosbag2-compatible MCAP bags: write and read them without rclpy.

``BagWriter`` writes a bag folder (``metadata.yaml`` + ``<name>_<k>.mcap``) that
``ros2 bag``, Foxglove and the ``rosbags`` library open; ``BagReader`` reads it back (or any
rosbag2 MCAP bag), also when its writer was killed. See docs/bag_format.md.
"""

from neony_ros.bag.errors import BagError
from neony_ros.bag.qos import DURATION_INFINITE_NS, DURATION_UNSPECIFIED_NS, QosRecord
from neony_ros.bag.reader import BagReader, installed_class, message_class, TopicInfo
from neony_ros.bag.writer import BagWriter, COMPRESSIONS, DEFAULT_CHUNK_SIZE

__all__ = ['BagError', 'BagReader', 'BagWriter', 'COMPRESSIONS', 'DEFAULT_CHUNK_SIZE',
           'DURATION_INFINITE_NS', 'DURATION_UNSPECIFIED_NS', 'QosRecord', 'TopicInfo',
           'installed_class', 'message_class']
