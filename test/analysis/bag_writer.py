"""Made-up bags for the analysis tests: written by ``mcap_ros2``, types from ``rosbags``."""
from __future__ import annotations

from pathlib import Path


def write_bag(path: Path, events: list, simulator: dict) -> None:
    """``events``: (log time s, topic, msgtype, payload dict), written by ``mcap_ros2``."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with path.open('wb') as f:
        writer = Writer(f, compression=CompressionType.ZSTD)
        schemas = {}
        for msgtype in sorted({e[2] for e in events}):
            schemas[msgtype] = writer.register_msgdef(
                msgtype, store.generate_msgdef(msgtype, ros_version=2)[0])
        writer.add_metadata('i2c_ros.simulator_parameters', simulator)
        for t, topic, msgtype, payload in events:
            ns = int(1e9 + t * 1e9)
            writer.write_message(topic, schemas[msgtype], payload, log_time=ns, publish_time=ns)
        writer.finish()
