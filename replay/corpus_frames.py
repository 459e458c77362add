"""The images a robot saved on turns, read back from logs as per-image object lists.

Each ``/corpus/frame`` event carries the saved image's stamp and the detections in it; with
``redetect`` the oracle detector runs again on the logged instance mask and depth of that image
(the instance-to-class table comes from the log's scene attachment, where instance ids follow the
scene file's order).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.perception import CameraFrame, OracleDetector
from objnav.semantic.corpus import ImageObjects
from replay.errors import ReplayError
from replay.reader import LogReader


def _instance_classes(reader: LogReader) -> dict[int, str]:
    from objnav.world.scene import parse_scene

    text = reader.attachment("scene.toml")
    if text is None:
        raise ReplayError(f"{reader.path}: no scene.toml attachment, so the logged instance ids "
                          "cannot be re-detected (use the logged detections)")
    scene = parse_scene(text.decode("utf-8"), Path(f"{reader.path}#scene.toml"))
    return scene.instance_classes()


def _redetect(reader: LogReader, detector: OracleDetector, stamp_ns: int) -> list[c.Detection]:
    found: dict[str, object] = {}
    intrinsics = None
    for message in reader.messages([Topic.INSTANCES, Topic.DEPTH_IMAGE, Topic.CAMERA_INFO,
                                    Topic.COLOR_IMAGE], stamp_ns, stamp_ns + 1):
        if message.topic == Topic.CAMERA_INFO:
            intrinsics = c.camera_info_from_msg(message.message)
        else:
            found[message.topic] = message.message
    if intrinsics is None or Topic.INSTANCES not in found or Topic.DEPTH_IMAGE not in found:
        raise ReplayError(f"{reader.path}: no camera info, depth and instance images at "
                          f"{stamp_ns} for a saved frame")
    rgb = c.image_from_msg(found[Topic.COLOR_IMAGE]) if Topic.COLOR_IMAGE in found else None
    depth = c.image_from_msg(found[Topic.DEPTH_IMAGE])
    import numpy as np

    frame = CameraFrame(stamp_ns, intrinsics,
                        rgb if rgb is not None else np.zeros((*depth.shape, 3), np.uint8),
                        depth, c.image_from_msg(found[Topic.INSTANCES]))
    return detector.detect(frame)


def saved_images(paths: Iterable[str | os.PathLike[str]], *,
                 redetect: bool = False) -> list[ImageObjects]:
    images = []
    for path in paths:
        with LogReader(path) as reader:
            topics = {t.topic for t in reader.topics()}
            if Topic.CORPUS_FRAME not in topics:
                raise ReplayError(f"{reader.path}: no {Topic.CORPUS_FRAME} topic (no frames "
                                  "were saved on turns in this run)")
            detector = OracleDetector(_instance_classes(reader)) if redetect else None
            for message in reader.messages([Topic.CORPUS_FRAME]):
                frame = c.corpus_frame_from_msg(message.message)
                detections = (_redetect(reader, detector, frame.image_stamp_ns)
                              if detector is not None else list(frame.detections))
                images.append(ImageObjects(
                    source=str(reader.path), image_id=str(frame.image_stamp_ns),
                    objects=tuple((d.class_name, d.box) for d in detections),
                    place_type=frame.place_type, log_time_ns=message.log_time_ns))
    return images
