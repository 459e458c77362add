"""Small pristine logs from three writers: objnav's (recorders.logwriter, in each compression), the
mcap package's own Writer, and rosbags' rosbag2 writer with mcap storage. Each has several
chunks."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as BagWriter
from rosbags.typesys import Stores, get_typestore

from recorders.logwriter import Compression, WriterOptions
from recorders.synthetic import SyntheticConfig
from tests.conftest import write_synthetic

TINY = SyntheticConfig(duration_s=1.0, camera_rate_hz=5.0, odom_rate_hz=20.0, width=32,
                       height=24, seed=11)
STORE = get_typestore(Stores.ROS2_HUMBLE)
STRING = "std_msgs/msg/String"
POINT = "geometry_msgs/msg/Point"


def objnav_log(compression: Compression) -> Callable[[Path], Path]:
    def write(path: Path) -> Path:
        write_synthetic(path, TINY, WriterOptions(compression=compression, chunk_size=4096))
        return path

    return write


def mcap_writer_log(path: Path) -> Path:
    """The mcap package's Writer on its own: ros2msg schemas, CDR messages, an attachment and
    a metadata record, 2 KiB chunks."""
    string, point = STORE.types[STRING], STORE.types[POINT]
    with open(path, "wb") as stream:
        writer = McapWriter(stream, chunk_size=2048, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="fault-suite")
        text = writer.register_schema(STRING, "ros2msg", b"string data\n")
        where = writer.register_schema(POINT, "ros2msg", b"float64 x\nfloat64 y\nfloat64 z\n")
        chatter = writer.register_channel("/chatter", "cdr", text)
        position = writer.register_channel("/position", "cdr", where)
        for i in range(80):
            t = 1_000_000_000 + i * 25_000_000
            writer.add_message(chatter, t, bytes(STORE.serialize_cdr(string(data=f"m{i}" * 9),
                                                                      STRING)), t, i)
            writer.add_message(position, t + 1, bytes(STORE.serialize_cdr(
                point(x=float(i), y=-float(i), z=0.5), POINT)), t + 1, i)
        writer.add_attachment(5, 5, "notes.txt", "text/plain", b"made by the fault suite")
        writer.add_metadata("fault-suite", {"seed": "11"})
        writer.finish()
    return path


def rosbags_log(path: Path) -> Path:
    """A rosbag2 with mcap storage from rosbags (uncompressed chunks of 1 MiB, no CRCs, as
    rosbags writes them): small images, so that there are several chunks."""
    image = STORE.types["sensor_msgs/msg/Image"]
    header = STORE.types["std_msgs/msg/Header"]
    stamp = STORE.types["builtin_interfaces/msg/Time"]
    rng = np.random.default_rng(11)
    folder = path.with_suffix("")
    with BagWriter(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        camera = writer.add_connection("/image", image.__msgtype__, typestore=STORE)
        for i in range(80):
            pixels = rng.integers(0, 255, size=64 * 160 * 3, dtype=np.uint8)
            msg = image(header=header(stamp=stamp(sec=3, nanosec=i), frame_id="cam"),
                        height=64, width=160, encoding="rgb8", is_bigendian=0, step=160 * 3,
                        data=pixels)
            writer.write(camera, 3_000_000_000 + i * 50_000_000,
                         STORE.serialize_cdr(msg, image.__msgtype__))
    written = sorted(folder.glob("*.mcap"))
    assert len(written) == 1
    written[0].rename(path)
    return path


WRITERS: dict[str, Callable[[Path], Path]] = {
    "objnav-zstd": objnav_log(Compression.ZSTD),
    "objnav-lz4": objnav_log(Compression.LZ4),
    "objnav-none": objnav_log(Compression.NONE),
    "mcap-writer": mcap_writer_log,
    "rosbags": rosbags_log,
}
