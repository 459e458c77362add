"""The QoS objnav's publishers offer, one definition for the logs' channel metadata and the
rosbag2 export: reliable, keep last 10; maps and static transforms latched (transient local,
keep last 1) so that a late subscriber still gets the last one."""

from __future__ import annotations

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

# The channel metadata key rosbag2's mcap storage writes the QoS under.
QOS_METADATA_KEY = "offered_qos_profiles"
# ROS 2's "infinite" duration, as rosbag2 records it for default QoS.
INFINITE = QosTime(2147483647, 4294967295)
# Topics whose publishers latch (a late subscriber still gets the last message).
LATCHED_TOPICS = frozenset({"/map", "/tf_static"})


def offered_qos(topic: str) -> Qos:
    """What objnav's publisher of ``topic`` offers."""
    latched = topic in LATCHED_TOPICS
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=1 if latched else 10,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=INFINITE,
        lifespan=INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE,
        avoid_ros_namespace_conventions=False,
    )


def channel_metadata(topic: str) -> dict[str, str]:
    """The channel metadata of ``topic`` as rosbag2 writes it in an mcap file: the offered QoS
    as the YAML string of its metadata version 8 (what Humble and later read)."""
    # rosbags' rosbag2 package is imported here, by the first channel, not by every command.
    from rosbags.rosbag2.metadata import dump_qos_v8

    return {QOS_METADATA_KEY: dump_qos_v8([offered_qos(topic)])}
