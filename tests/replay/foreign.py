"""Logs written by other tools than objnav, for the reader to prove itself on."""

from __future__ import annotations

from pathlib import Path

from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

# A type no store knows: only the schema text inside the log defines it.
CUSTOM_MSGDEF = """string label
float64[] values
geometry_msgs/Point where
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
"""


def write_with_mcap_ros2(path: Path, count: int = 10) -> None:
    """A ros2 MCAP from the mcap-ros2-support writer, with a custom type and a String topic."""
    with open(path, "wb") as f:
        writer = McapRos2Writer(f)
        custom = writer.register_msgdef("lab_msgs/msg/Reading", CUSTOM_MSGDEF)
        text = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        for i in range(count):
            t = 1_000_000_000 + i * 50_000_000
            writer.write_message("/reading", custom, {"label": f"r{i}", "values": [i, i / 2],
                                                      "where": {"x": i, "y": 0.0, "z": 1.0}},
                                 log_time=t, publish_time=t, sequence=i)
            writer.write_message("/chatter", text, {"data": f"hello {i}"}, log_time=t + 1,
                                 publish_time=t + 1)
        writer.finish()


def write_with_rosbags(folder: Path, count: int = 10) -> Path:
    """A rosbag2 with mcap storage written by rosbags, as `ros2 bag record` lays it out."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    string = store.types["std_msgs/msg/String"]
    imu = store.types["sensor_msgs/msg/Imu"]
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection("/chatter", string.__msgtype__, typestore=store)
        imu_conn = writer.add_connection("/imu", imu.__msgtype__, typestore=store)
        header = store.types["std_msgs/msg/Header"]
        stamp = store.types["builtin_interfaces/msg/Time"]
        quaternion = store.types["geometry_msgs/msg/Quaternion"]
        vector = store.types["geometry_msgs/msg/Vector3"]
        import numpy as np

        for i in range(count):
            t = 2_000_000_000 + i * 100_000_000
            writer.write(chatter, t, store.serialize_cdr(string(data=f"m{i}"), string.__msgtype__))
            msg = imu(header=header(stamp=stamp(sec=2, nanosec=i), frame_id="imu"),
                      orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                      orientation_covariance=np.zeros(9),
                      angular_velocity=vector(x=0.0, y=0.0, z=float(i)),
                      angular_velocity_covariance=np.zeros(9),
                      linear_acceleration=vector(x=0.0, y=0.0, z=9.81),
                      linear_acceleration_covariance=np.zeros(9))
            writer.write(imu_conn, t + 5, store.serialize_cdr(msg, imu.__msgtype__))
    files = sorted(folder.glob("*.mcap"))
    assert len(files) == 1
    return files[0]


def write_json_mcap(path: Path) -> None:
    """An MCAP of another profile and encoding (JSON), which objnav must refuse clearly."""
    from mcap.writer import Writer as McapWriter

    with open(path, "wb") as f:
        writer = McapWriter(f)
        writer.start(profile="", library="test")
        schema = writer.register_schema("Thing", "jsonschema", b'{"type": "object"}')
        channel = writer.register_channel("/things", "json", schema)
        writer.add_message(channel, 1, b'{"a": 1}', 1)
        writer.finish()
