"""Native logs carry the offered QoS in channel metadata, as rosbag2's mcap storage writes it."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from rosbags.rosbag2.metadata import parse_qos

from recorders.logwriter.qos import QOS_METADATA_KEY, offered_qos


def test_every_channel_offers_its_qos(synthetic_log: Path) -> None:
    with open(synthetic_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    channels = {ch.topic: ch.metadata for ch in summary.channels.values()}
    assert "/map" in channels and "/odom" in channels
    for topic, metadata in channels.items():
        assert set(metadata) == {QOS_METADATA_KEY}
        assert parse_qos(metadata[QOS_METADATA_KEY]) == [offered_qos(topic)]
    # rosbag2's version 8 YAML: enum values as numbers, one profile in a list.
    (latched,) = parse_qos(channels["/map"][QOS_METADATA_KEY])
    assert latched.durability is QosDurability.TRANSIENT_LOCAL and latched.depth == 1
    assert latched.reliability is QosReliability.RELIABLE
    assert channels["/map"][QOS_METADATA_KEY].startswith("- avoid_ros_namespace_conventions: false")
    assert "durability: 1\n" in channels["/map"][QOS_METADATA_KEY]
    (sensor,) = parse_qos(channels["/camera/color/image_raw"][QOS_METADATA_KEY])
    assert sensor.durability is QosDurability.VOLATILE
    assert sensor.reliability is QosReliability.RELIABLE
    assert sensor.history is QosHistory.KEEP_LAST and sensor.depth == 10
