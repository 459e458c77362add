"""``objnav import DIR`` of a TUM RGB-D folder or an image folder: one objnav log.

Colour images go to ``/camera/color/image_raw`` (rgb8) with the camera's
``/camera/color/camera_info`` at the same stamp, depth to ``/camera/depth/image_raw`` (16UC1 mm),
ground truth to ``/ground_truth/pose`` (frame ``world``), accelerations to ``/imu``. Every
message keeps the source's stamp, as header stamp and log time. Colour and depth are written each
at its own stamp, as a camera driver publishes them: replay pairs them (nearest stamp within
0.02 s, TUM's associate.py rule), and the source's stamps stay in the log for evaluation.

Bad input stops the import with a one-line error naming the file (and the line that listed it);
the log is written beside its destination and appears only when complete.
"""

from __future__ import annotations

import heapq
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from enum import IntEnum
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from objnav.messages import convert as c
from objnav.messages import message_class
from objnav.messages.topics import Topic
from objnav.messages.typestore import typestore
from recorders.bags.errors import IncompleteImportError
from recorders.bags.output import atomic_log, check_output
from recorders.bags.summary import SUMMARY_ATTACHMENT, Action, ImportSummary, TopicRow
from recorders.folders.camera import PRESETS, CameraModel, Preset, load_calibration
from recorders.folders.errors import FolderError
from recorders.folders.images import MM_PER_METRE, read_colour, read_depth_mm
from recorders.folders.source import AccelLine, FolderRun, ImageFile, Listing, PoseLine
from recorders.logwriter import Attachment, RunMetadata, WriterOptions
from recorders.logwriter.writer import LogWriter

log = logging.getLogger("recorders.folders")

CAMERA_FRAME = "camera"  # the frame the simulator's images carry as well
WORLD_FRAME = "world"
IMU_FRAME = "imu"
IMU_TOPIC = "/imu"
IMU_TYPE = "sensor_msgs/msg/Imu"
SOURCE = "import"


@dataclass(frozen=True)
class FolderImportOptions:
    camera: Preset | None = None
    calibration: Path | None = None
    depth_per_metre: Fraction | None = None  # overrides the format's (TUM 5000, folders mm)
    overwrite: bool = False
    target: str = ""
    progress: bool = False
    writer: WriterOptions | None = None
    allow_partial: bool = False  # write the log even when every depth image is zeros


class _Stream(IntEnum):
    """The streams in the order they are written at one stamp."""

    COLOUR = 0
    DEPTH = 1
    POSE = 2
    ACCEL = 3


@dataclass(frozen=True)
class CameraChoice:
    model: CameraModel
    kind: str  # the summary's type column
    note: str  # where it came from


def choose_camera(run: FolderRun, options: FolderImportOptions) -> CameraChoice:
    if options.calibration is not None:
        return CameraChoice(load_calibration(options.calibration), "calibration file",
                            "--calibration")
    if options.camera is not None:
        return CameraChoice(PRESETS[options.camera], "camera preset", "--camera")
    if run.camera_guess is not None:
        return CameraChoice(PRESETS[run.camera_guess], "camera preset",
                            f"{run.camera_reason}; --camera or --calibration to change")
    choices = "|".join(p.value for p in Preset)
    raise FolderError(f"{run.root}: which camera? give --camera {choices} or --calibration FILE "
                      f"({run.camera_reason})")


def _events(run: FolderRun) -> Iterator[tuple[int, _Stream, int]]:
    """(stamp, stream, index) of everything to write, in stamp order."""
    streams: list[list[tuple[int, _Stream, int]]] = [
        [(image.stamp_ns, _Stream.COLOUR, i) for i, image in enumerate(run.colour)],
        [(image.stamp_ns, _Stream.DEPTH, i) for i, image in enumerate(run.depth)],
        [(pose.stamp_ns, _Stream.POSE, i) for i, pose in enumerate(run.poses)],
        [(line.stamp_ns, _Stream.ACCEL, i) for i, line in enumerate(run.accel)],
    ]
    return heapq.merge(*streams)


def _imu_message(line: AccelLine) -> Any:
    vector = message_class("geometry_msgs/msg/Vector3")
    unknown = np.zeros(9)
    unknown[0] = -1.0  # REP 145: -1 in the first element means the quantity is not measured
    ax, ay, az = line.acceleration
    return message_class(IMU_TYPE)(
        header=c.header_to_msg(line.stamp_ns, IMU_FRAME),
        orientation=message_class("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=unknown.copy(), angular_velocity=vector(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=unknown.copy(),
        linear_acceleration=vector(x=ax, y=ay, z=az), linear_acceleration_covariance=np.zeros(9))


def _pose_message(pose: PoseLine) -> Any:
    return c.pose_stamped_to_msg(c.StampedPose(pose.stamp_ns, WORLD_FRAME,
                                               c.Pose(pose.position, pose.orientation)))


class _Writer:
    """Writes the run's messages, checking every image against the camera and the first one."""

    def __init__(self, run: FolderRun, camera: CameraModel, per_metre: Fraction | None,
                 writer: LogWriter) -> None:
        self.run = run
        self.camera = camera
        self.per_metre = per_metre
        self.writer = writer
        self.depth_with_readings = 0

    def _check_size(self, image: ImageFile, pixels: np.ndarray, what: str) -> None:
        height, width = pixels.shape[:2]
        if (width, height) != (self.camera.width, self.camera.height):
            where = f"{image.origin}: {image.path}" if image.origin != str(image.path) else str(image.path)
            raise FolderError(f"{where}: {what} image of {width}x{height} px, but the camera "
                              f"({self.camera.name}) and the other images are "
                              f"{self.camera.width}x{self.camera.height}")

    def write(self, stamp: int, stream: _Stream, index: int) -> None:
        if stream is _Stream.COLOUR:
            image = self.run.colour[index]
            rgb = read_colour(image)
            self._check_size(image, rgb, "colour")
            self.writer.write(Topic.COLOR_IMAGE.value, c.image_to_msg(
                rgb, c.ImageEncoding.RGB8, stamp, CAMERA_FRAME), stamp)
            self.writer.write(Topic.CAMERA_INFO.value, self.camera.message(stamp, CAMERA_FRAME),
                              stamp)
        elif stream is _Stream.DEPTH:
            image = self.run.depth[index]
            mm = read_depth_mm(image, self.per_metre)
            self._check_size(image, mm, "depth")
            self.depth_with_readings += bool(np.any(mm))
            self.writer.write(Topic.DEPTH_IMAGE.value, c.image_to_msg(
                mm, c.ImageEncoding.TYPE_16UC1, stamp, CAMERA_FRAME), stamp)
        elif stream is _Stream.POSE:
            self.writer.write(Topic.GROUND_TRUTH_POSE.value, _pose_message(self.run.poses[index]),
                              stamp)
        else:
            self.writer.write(IMU_TOPIC, _imu_message(self.run.accel[index]), stamp)


def _depth_note(per_metre: Fraction | None, given: bool) -> str:
    if per_metre is None:
        return "16-bit mm, float m"
    scale = f"value / {per_metre} = m" if per_metre != MM_PER_METRE else "16-bit mm"
    return f"{scale} (--depth-scale)" if given else scale


def _row(listing: Listing, target: str, target_type: str, count: int, note: str = "") -> TopicRow:
    notes = "; ".join(n for n in (note, listing.note) if n)
    return TopicRow(listing.name, listing.kind, Action.MAPPED, target, target_type, count, count,
                    note=notes)


def _summary(run: FolderRun, output: Path, choice: CameraChoice, per_metre: Fraction | None,
             given_scale: bool) -> ImportSummary:
    image = "sensor_msgs/msg/Image"
    camera = choice.model
    rows = [
        _row(run.colour_listing, Topic.COLOR_IMAGE.value, image, len(run.colour), "rgb8"),
        TopicRow(camera.name, choice.kind, Action.MAPPED, Topic.CAMERA_INFO.value,
                 "sensor_msgs/msg/CameraInfo", len(run.colour), len(run.colour),
                 note=f"{camera.width}x{camera.height} fx {camera.fx:g} fy {camera.fy:g} cx "
                      f"{camera.cx:g} cy {camera.cy:g}, {camera.distortion_model} "
                      f"{' '.join(f'{d:g}' for d in camera.distortion)}; {choice.note}"),
        _row(run.depth_listing, Topic.DEPTH_IMAGE.value, image, len(run.depth),
             f"to 16UC1 mm, {_depth_note(per_metre, given_scale)}"),
    ]
    if run.poses_listing is not None:
        rows.append(_row(run.poses_listing, Topic.GROUND_TRUTH_POSE.value,
                         "geometry_msgs/msg/PoseStamped", len(run.poses), f"frame {WORLD_FRAME}"))
    if run.accel_listing is not None:
        rows.append(_row(run.accel_listing, IMU_TOPIC, IMU_TYPE, len(run.accel),
                         "linear acceleration only"))
    return ImportSummary(str(output), (str(run.root),), run.format.value, tuple(rows))


def import_folder(run: FolderRun, output: Path,
                  options: FolderImportOptions | None = None) -> ImportSummary:
    """Write ``run`` to the objnav log ``output``; the summary says what went where."""
    from tqdm import tqdm

    options = options or FolderImportOptions()
    check_output(output, overwrite=options.overwrite, inputs=[run.root])
    choice = choose_camera(run, options)
    camera = choice.model
    per_metre = options.depth_per_metre or run.depth_per_metre
    summary = _summary(run, output, choice, per_metre, options.depth_per_metre is not None)
    total = len(run.colour) + len(run.depth) + len(run.poses) + len(run.accel)
    with atomic_log(output, typestore(), options.writer) as log_writer:
        writer = _Writer(run, camera, per_metre, log_writer)
        with tqdm(total=total, unit="msg", desc="import", leave=False,
                  disable=None if options.progress else True) as bar:
            for stamp, stream, index in _events(run):
                writer.write(stamp, stream, index)
                bar.update(1)
        if not writer.depth_with_readings:
            problem = (f"every one of the {len(run.depth)} depth images is zeros once converted "
                       f"({_depth_note(per_metre, False)}); is --depth-scale right?")
            if not options.allow_partial:
                raise IncompleteImportError(f"{run.root}: {problem} (--allow-partial writes the "
                                            "log all the same)", summary)
            log.warning("%s: %s", run.root, problem)
        log_writer.add_run_metadata(RunMetadata(seed=0, target=options.target, source=SOURCE, extra={
            "format": run.format.value, "folder": str(run.root), "camera": camera.name}))
        log_writer.attach(Attachment(SUMMARY_ATTACHMENT, "application/json", summary.dumps()))
    return summary
