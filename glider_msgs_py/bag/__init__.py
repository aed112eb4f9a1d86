"""rosbag2-compatible MCAP bags without rosbag2: message definitions, a chunk-flushing writer and a
reader that survives a recording killed mid-write.

Layout written (the rosbag2/Jazzy convention, readable by `ros2 bag info/play`, Foxglove and the
`mcap` tools)::

    <bag_dir>/metadata.yaml                 rosbag2_bagfile_information, version 9
    <bag_dir>/<basename(bag_dir)>_0.mcap     profile "ros2", schemas "ros2msg", messages "cdr"

Durability: the writer closes the open chunk, flushes and fsyncs the file as soon as a message's
log time is `chunk_period_s` or more past the first message of that chunk, so after a SIGKILL at
most `chunk_period_s` of log time is lost; `read_bag` reads such a file sequentially (no footer
needed) and stops cleanly at the first damaged record.

Modules, as rosbags splits them: layout (the directory and metadata constants), definitions (the
.msg schemas and type names), qos, writer, reader, repair, and decode (the only one needing rclpy,
imported when called). No rclpy at module level anywhere here.
"""
from glider_msgs_py.bag.decode import decode_bag
from glider_msgs_py.bag.definitions import (
                                            full_type,
                                            message_class,
                                            message_definition,
                                            split_type,
                                            stamp_ns,
                                            starts_with_stamp,
                                            type_description_hash,
)
from glider_msgs_py.bag.layout import METADATA_FILE
from glider_msgs_py.bag.qos import qos_list, qos_to_dict
from glider_msgs_py.bag.reader import (
                                            BagDamaged,
                                            bag_files,
                                            bag_topics,
                                            mcap_readable,
                                            read_bag,
                                            read_metadata,
)
from glider_msgs_py.bag.repair import repair_bag
from glider_msgs_py.bag.writer import BagWriter

__all__ = [
    "METADATA_FILE", "BagDamaged", "BagWriter", "bag_files", "bag_topics", "decode_bag", "full_type",
    "mcap_readable", "message_class", "message_definition", "qos_list", "qos_to_dict", "read_bag",
    "read_metadata", "repair_bag", "split_type", "stamp_ns", "starts_with_stamp", "type_description_hash",
]
