"""Decoders from the bags' own definitions, and re-typing ROS 1 messages into ROS 2 types."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.interfaces import MessageDefinitionFormat

from recorders.bags.sources import BagKind, SourceConnection
from recorders.bags.types import DefinitionProblem, TypeRegistry
from tests.recorders.bags.bagfiles import T0, WIDGET_TYPE, Messages, ros1_store, ros2_store


def connection(msgtype: str, definition: str, kind: BagKind = BagKind.ROS1) -> SourceConnection:
    return SourceConnection(Path("x.bag"), kind, "/t", msgtype, MessageDefinitionFormat.MSG,
                            definition, 1, None)  # type: ignore[arg-type]


def ros1_definition(msgtype: str) -> str:
    return ros1_store().generate_msgdef(msgtype)[0]


def roundtrip(registry: TypeRegistry, msgtype: str, message: Any, definition: str) -> Any:
    decoder = registry.decoder(connection(msgtype, definition))
    decoded = decoder.decode(ros1_store().serialize_ros1(message, msgtype))
    retyped = registry.retyper(decoder, msgtype)(decoded)
    return registry.target.deserialize_cdr(registry.target.serialize_cdr(retyped, msgtype), msgtype)


def test_ros1_camera_info_becomes_the_ros2_type() -> None:
    m = Messages(ros1_store())
    info = m.camera_info(T0 + 1, 32, 24, 30.0)
    out = roundtrip(TypeRegistry(), "sensor_msgs/msg/CameraInfo", info,
                    ros1_definition("sensor_msgs/msg/CameraInfo"))
    assert not hasattr(out.header, "seq") and out.header.frame_id == "camera_rgb"
    assert out.header.stamp.sec == T0 // 10**9 and out.header.stamp.nanosec == 1
    assert np.array_equal(out.k, info.K) and np.array_equal(out.p, info.P)
    assert out.width == 32 and out.distortion_model == "plumb_bob"


def test_a_foreign_type_is_registered_from_its_definition_and_keeps_every_field() -> None:
    registry = TypeRegistry()
    m = Messages(ros1_store())
    widget = m.widget(T0, "gear", [3, 1, 4], 2.5)
    source = connection(WIDGET_TYPE, ros1_definition(WIDGET_TYPE))
    decoder = registry.decoder(source)
    registry.keep_type(source, decoder)
    assert WIDGET_TYPE in registry.target.fielddefs
    text, _ = registry.target.generate_msgdef(WIDGET_TYPE, ros_version=2)
    assert text.startswith("std_msgs/Header header\nstring label\nint32[] counts\nfloat64 weight")
    out = roundtrip(registry, WIDGET_TYPE, widget, ros1_definition(WIDGET_TYPE))
    assert (out.label, list(out.counts), out.weight) == ("gear", [3, 1, 4], 2.5)


def test_a_field_the_ros2_type_lacks_makes_the_topic_incompatible() -> None:
    # ROS 1's vision_msgs hypotheses carried id and score where ROS 2's carry a hypothesis.
    old = "int64 id\nfloat64 score\ngeometry_msgs/PoseWithCovariance pose\n" + "=" * 80 + (
        "\nMSG: geometry_msgs/PoseWithCovariance\ngeometry_msgs/Pose pose\nfloat64[36] covariance\n"
        + "=" * 80 + "\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\n"
        "geometry_msgs/Quaternion orientation\n" + "=" * 80 + "\nMSG: geometry_msgs/Point\n"
        "float64 x\nfloat64 y\nfloat64 z\n" + "=" * 80 + "\nMSG: geometry_msgs/Quaternion\n"
        "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n")
    registry = TypeRegistry()
    decoder = registry.decoder(connection("vision_msgs/msg/ObjectHypothesisWithPose", old))
    with pytest.raises(DefinitionProblem) as caught:
        registry.retyper(decoder, "vision_msgs/msg/ObjectHypothesisWithPose")
    assert caught.value.reason == TypeRegistry.INCOMPATIBLE
    assert "ObjectHypothesisWithPose.id has no place in the ROS 2 type" in caught.value.note


def test_fields_the_source_lacks_get_zero_values() -> None:
    registry = TypeRegistry()
    # An old Odometry without twist: the ROS 2 type still gets a zero twist.
    separator = "=" * 80
    dependencies = ros1_definition("nav_msgs/msg/Odometry").split(separator, 1)[1]
    old = ("std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
           + separator + dependencies)
    decoder = registry.decoder(connection("nav_msgs/msg/Odometry", old))
    m = Messages(decoder.store)
    full = Messages(ros1_store()).odometry(T0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))
    partial = decoder.store.types["nav_msgs/msg/Odometry"](
        header=m.header(T0, "odom"), child_frame_id="base", pose=full.pose)
    out = registry.retyper(decoder, "nav_msgs/msg/Odometry")(partial)
    data = registry.target.serialize_cdr(out, "nav_msgs/msg/Odometry")
    back = registry.target.deserialize_cdr(data, "nav_msgs/msg/Odometry")
    assert back.pose.pose.position.z == 3.0 and back.twist.twist.linear.x == 0.0
    assert np.array_equal(back.twist.covariance, np.zeros(36))


def test_definitions_that_are_missing_or_broken() -> None:
    registry = TypeRegistry()
    missing = connection("acme_msgs/msg/Nothing", "")
    with pytest.raises(DefinitionProblem, match="no definition of acme_msgs/msg/Nothing") as caught:
        registry.decoder(missing)
    assert caught.value.reason == TypeRegistry.NO_DEFINITION
    # Standard types decode without one: ROS 1 from Noetic, ROS 2 from objnav's Humble store.
    assert registry.decoder(connection("sensor_msgs/msg/Image", "")).msgtype == "sensor_msgs/msg/Image"
    ros2 = registry.decoder(connection("vision_msgs/msg/Detection2DArray", "", BagKind.ROS2_MCAP))
    assert registry.same_definition(ros2)
    assert registry.decoder(connection("mask_rcnn_ros/msg/Result", "", BagKind.ROS2_MCAP))
    with pytest.raises(DefinitionProblem) as broken:
        registry.decoder(connection("acme_msgs/msg/Bad", "flaot64 x\nint32[ y\n"))
    assert broken.value.reason == TypeRegistry.BAD_DEFINITION


def test_ros2_definitions_equal_to_ours_pass_bytes_through() -> None:
    store = ros2_store()
    registry = TypeRegistry()
    text, _ = store.generate_msgdef("nav_msgs/msg/Odometry", ros_version=2)
    same = registry.decoder(connection("nav_msgs/msg/Odometry", text, BagKind.ROS2_MCAP))
    assert registry.same_definition(same)
    ros1 = registry.decoder(connection("nav_msgs/msg/Odometry", ros1_definition("nav_msgs/msg/Odometry")))
    assert not registry.same_definition(ros1)
