"""Small ROS 1 and ROS 2 bags written with rosbags, and the messages that go in them."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from rosbags import rosbag1, rosbag2
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from objnav.messages.typestore import new_typestore
from recorders.bags.types import bag_message_definitions

NS = 1_000_000_000
T0 = 1_700_000_000 * NS  # a plausible wall-clock epoch for receive times and stamps

# A custom type no store knows; bags carry it with or without its definition.
WIDGET_TYPE = "acme_msgs/msg/Widget"
WIDGET_MSG = "std_msgs/Header header\nstring label\nint32[] counts\nfloat64 weight\n"
SECRET_TYPE = "acme_msgs/msg/Secret"
SECRET_MSG = "uint32 code\n"


def _with_customs(store: Typestore) -> Typestore:
    types: dict[str, Any] = {}
    for name, text in bag_message_definitions().items():
        types.update(get_types_from_msg(text, name))
    types.update(get_types_from_msg(WIDGET_MSG, WIDGET_TYPE))
    types.update(get_types_from_msg(SECRET_MSG, SECRET_TYPE))
    if "tf2_msgs/msg/TFMessage" not in store.fielddefs:  # rosbags' Noetic store lacks tf2_msgs
        types.update(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                        "tf2_msgs/msg/TFMessage"))
        # ROS 1 bags from before tf2 carry TF as tf/tfMessage.
        types.update(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                        "tf/msg/tfMessage"))
    store.register(types)
    return store


def ros1_store() -> Typestore:
    return _with_customs(get_typestore(Stores.ROS1_NOETIC))


def ros2_store() -> Typestore:
    return _with_customs(new_typestore())


@dataclass(frozen=True)
class Entry:
    topic: str
    msgtype: str
    t_ns: int  # receive time
    message: Any


class Messages:
    """Builds messages of one store (ROS 1 or ROS 2), so one scenario fits both kinds of bag."""

    def __init__(self, store: Typestore) -> None:
        self.store = store
        self.ros1 = "seq" in dict(store.fielddefs["std_msgs/msg/Header"][1])

    def cls(self, name: str) -> Any:
        return self.store.types[name]

    def time(self, t_ns: int) -> Any:
        return self.cls("builtin_interfaces/msg/Time")(sec=t_ns // NS, nanosec=t_ns % NS)

    def header(self, t_ns: int, frame: str) -> Any:
        fields: dict[str, Any] = {"stamp": self.time(t_ns), "frame_id": frame}
        if self.ros1:
            fields["seq"] = 7
        return self.cls("std_msgs/msg/Header")(**fields)

    def image(self, t_ns: int, array: np.ndarray, encoding: str, frame: str = "camera_rgb",
              pad: int = 0, bigendian: bool = False) -> Any:
        height, width = array.shape[:2]
        row = array.reshape(height, -1)
        if bigendian:
            row = row.astype(row.dtype.newbyteorder(">"))
        raw = np.ascontiguousarray(row).view(np.uint8).reshape(height, -1)
        if pad:
            raw = np.hstack([raw, np.full((height, pad), 0xAB, np.uint8)])
        return self.cls("sensor_msgs/msg/Image")(
            header=self.header(t_ns, frame), height=height, width=width, encoding=encoding,
            is_bigendian=int(bigendian), step=raw.shape[1], data=raw.reshape(-1))

    def compressed(self, t_ns: int, data: bytes, fmt: str, frame: str = "camera_rgb") -> Any:
        return self.cls("sensor_msgs/msg/CompressedImage")(
            header=self.header(t_ns, frame), format=fmt, data=np.frombuffer(data, np.uint8))

    def camera_info(self, t_ns: int, width: int, height: int, fx: float) -> Any:
        k = np.array([fx, 0.0, width / 2, 0.0, fx, height / 2, 0.0, 0.0, 1.0])
        p = np.zeros(12)
        p[[0, 2, 5, 6, 10]] = [fx, width / 2, fx, height / 2, 1.0]
        names = ("D", "K", "R", "P") if self.ros1 else ("d", "k", "r", "p")
        roi = self.cls("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0,
                                                          width=0, do_rectify=False)
        return self.cls("sensor_msgs/msg/CameraInfo")(
            header=self.header(t_ns, "camera_rgb"), height=height, width=width,
            distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi,
            **dict(zip(names, (np.zeros(5), k, np.eye(3).reshape(-1), p), strict=True)))

    def point(self, xyz: tuple[float, float, float]) -> Any:
        return self.cls("geometry_msgs/msg/Point")(x=xyz[0], y=xyz[1], z=xyz[2])

    def quaternion(self, q: tuple[float, float, float, float]) -> Any:
        return self.cls("geometry_msgs/msg/Quaternion")(x=q[0], y=q[1], z=q[2], w=q[3])

    def pose(self, xyz: tuple[float, float, float], q: tuple[float, float, float, float]) -> Any:
        return self.cls("geometry_msgs/msg/Pose")(position=self.point(xyz),
                                                   orientation=self.quaternion(q))

    def odometry(self, t_ns: int, xyz: tuple[float, float, float],
                 q: tuple[float, float, float, float], vx: float = 0.0) -> Any:
        vector = self.cls("geometry_msgs/msg/Vector3")
        twist = self.cls("geometry_msgs/msg/Twist")(linear=vector(x=vx, y=0.0, z=0.0),
                                                   angular=vector(x=0.0, y=0.0, z=0.1))
        covariance = np.arange(36, dtype=np.float64)
        return self.cls("nav_msgs/msg/Odometry")(
            header=self.header(t_ns, "odom"), child_frame_id="base_footprint",
            pose=self.cls("geometry_msgs/msg/PoseWithCovariance")(pose=self.pose(xyz, q),
                                                                   covariance=covariance),
            twist=self.cls("geometry_msgs/msg/TwistWithCovariance")(twist=twist,
                                                                     covariance=covariance))

    def pose_stamped(self, t_ns: int, frame: str, xyz: tuple[float, float, float],
                     q: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)) -> Any:
        return self.cls("geometry_msgs/msg/PoseStamped")(header=self.header(t_ns, frame),
                                                          pose=self.pose(xyz, q))

    def transform(self, t_ns: int, parent: str, child: str, xyz: tuple[float, float, float],
                  q: tuple[float, float, float, float]) -> Any:
        vector = self.cls("geometry_msgs/msg/Vector3")
        return self.cls("geometry_msgs/msg/TransformStamped")(
            header=self.header(t_ns, parent), child_frame_id=child,
            transform=self.cls("geometry_msgs/msg/Transform")(
                translation=vector(x=xyz[0], y=xyz[1], z=xyz[2]), rotation=self.quaternion(q)))

    def tf(self, *transforms: Any, msgtype: str = "tf2_msgs/msg/TFMessage") -> Any:
        return self.cls(msgtype)(transforms=list(transforms))

    def mask_rcnn(self, t_ns: int, boxes: list[tuple[int, int, int, int]], names: list[str],
                  ids: list[int], scores: list[float], masks: list[np.ndarray]) -> Any:
        roi = self.cls("sensor_msgs/msg/RegionOfInterest")
        return self.cls("mask_rcnn_ros/msg/Result")(
            header=self.header(t_ns, "camera_rgb"),
            boxes=[roi(x_offset=x, y_offset=y, width=w, height=h, do_rectify=False)
                   for x, y, w, h in boxes],
            class_ids=np.array(ids, dtype=np.int32), class_names=names,
            scores=np.array(scores, dtype=np.float32),
            masks=[self.image(t_ns, m, "mono8") for m in masks])

    def widget(self, t_ns: int, label: str, counts: list[int], weight: float) -> Any:
        return self.cls(WIDGET_TYPE)(header=self.header(t_ns, "acme"), label=label,
                                     counts=np.array(counts, dtype=np.int32), weight=weight)

    def secret(self, code: int) -> Any:
        return self.cls(SECRET_TYPE)(code=code)


def write_ros1(path: Path, entries: Iterable[Entry], store: Typestore,
               without_definition: frozenset[str] = frozenset()) -> Path:
    """A ROS 1 bag; types in ``without_definition`` get an empty message definition."""
    connections: dict[tuple[str, str], Any] = {}
    with rosbag1.Writer(path) as writer:
        for entry in entries:
            key = (entry.topic, entry.msgtype)
            if key not in connections:
                if entry.msgtype in without_definition:
                    _, md5 = store.generate_msgdef(entry.msgtype)
                    connections[key] = writer.add_connection(entry.topic, entry.msgtype,
                                                             msgdef="", md5sum=md5)
                else:
                    connections[key] = writer.add_connection(entry.topic, entry.msgtype,
                                                             typestore=store)
            writer.write(connections[key], entry.t_ns,
                         store.serialize_ros1(entry.message, entry.msgtype))
    return path


def write_ros2(path: Path, entries: Iterable[Entry], store: Typestore, storage: StoragePlugin,
               without_definition: frozenset[str] = frozenset()) -> Path:
    """A ROS 2 bag directory; types in ``without_definition`` get an empty definition."""
    connections: dict[tuple[str, str], Any] = {}
    with rosbag2.Writer(path, version=9, storage_plugin=storage) as writer:
        for entry in entries:
            key = (entry.topic, entry.msgtype)
            if key not in connections:
                if entry.msgtype in without_definition:
                    connections[key] = writer.add_connection(
                        entry.topic, entry.msgtype, msgdef="", rihs01=store.hash_rihs01(entry.msgtype))
                else:
                    connections[key] = writer.add_connection(entry.topic, entry.msgtype,
                                                             typestore=store)
            writer.write(connections[key], entry.t_ns,
                         store.serialize_cdr(entry.message, entry.msgtype))
    return path


def jpeg(rgb: np.ndarray, quality: int = 95) -> bytes:
    ok, data = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    return data.tobytes()


def png(array: np.ndarray) -> bytes:
    image = array[:, :, ::-1] if array.ndim == 3 else array
    ok, data = cv2.imencode(".png", image)
    assert ok
    return data.tobytes()


def compressed_depth(depth_mm: np.ndarray) -> bytes:
    """compressed_depth_image_transport's 16UC1 layout: a 12-byte ConfigHeader, then PNG."""
    header = np.array([0], np.int32).tobytes() + np.array([0.0, 0.0], np.float32).tobytes()
    return header + png(depth_mm)


def compressed_inverse_depth(depth_m: np.ndarray, quant: float = 100.0) -> tuple[bytes, np.ndarray]:
    """The 32FC1 layout: quantised inverse depth (a / (d - b)) as 16-bit PNG after the header.

    Returns the bytes and the metres the transport's decoder gives back from them.
    """
    depth_max, depth_quant_a = 10.0, quant
    depth_quant_b = depth_quant_a / depth_max
    valid = np.isfinite(depth_m) & (depth_m > 0) & (depth_m < depth_max)
    inverse = np.zeros(depth_m.shape, np.uint16)
    inverse[valid] = (depth_quant_a / depth_m[valid] + depth_quant_b).astype(np.uint16)
    header = (np.array([0], np.int32).tobytes()
              + np.array([depth_quant_a, depth_quant_b], np.float32).tobytes())
    a, b = np.float32(depth_quant_a), np.float32(depth_quant_b)
    back = np.where(inverse > 0, a / (inverse.astype(np.float64) - b), np.nan)
    return header + png(inverse), back
