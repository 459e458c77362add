"""Re-running detection over a log: every colour image through a detector, and a new log that is
the source with /detections replaced, and /detections/annotations, the detections drawn for
Foxglove, made anew from them.

Depth is matched to each colour image by header stamp: the nearest depth image within a
tolerance (a real camera's depth and colour stamps rarely agree exactly; the simulator's do).
Everything but the old detections is copied byte for byte, with its log and publish times; the
new detections carry the colour image's stamp and frame, at its log time, after the source's
messages of that time. The run metadata gains the detector's provenance (``extra.detect.*``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
from mcap.records import Schema

from objnav.hashing import file_sha256
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.messages.annotations import annotations_msg
from objnav.messages.errors import MessageError
from objnav.messages.typestore import typestore
from objnav.perception.detector import CameraFrame, Detector
from recorders.logwriter import RUN_METADATA, Attachment, RunMetadata, WriterOptions
from recorders.logwriter.metadata import software_versions
from recorders.logwriter.writer import ForeignSchema, ForeignTypesWriter
from replay.atomic import check_output
from replay.decode import normalise_type_name
from replay.errors import ReplayError
from replay.reader import LogMessage, LogReader

NS_PER_S = 1_000_000_000
# TUM RGB-D's associate.py pairs colour and depth frames within 20 ms; so does objnav.
DEFAULT_MAX_DEPTH_OFFSET_S = 0.02
# Used only to satisfy CameraFrame when a log has no camera info: without intrinsics no depth is
# given to the detector, so no position is ever computed from these.
_NO_INTRINSICS = c.Intrinsics(1, 1, 1.0, 1.0, 0.0, 0.0)
# A colour image whose depth has not come when a colour image this much newer arrives has none.
DEPTH_WAIT_NS = NS_PER_S
MAX_BUFFERED_DEPTH = 256


@dataclass(frozen=True)
class DetectTopics:
    color: str = Topic.COLOR_IMAGE.value
    depth: str = Topic.DEPTH_IMAGE.value
    camera_info: str = Topic.CAMERA_INFO.value
    detections: str = Topic.DETECTIONS.value
    annotations: str = Topic.DETECTION_ANNOTATIONS.value


@dataclass(frozen=True)
class NewDetections:
    log_time_ns: int
    stamp_ns: int
    frame_id: str
    detections: tuple[c.Detection, ...]
    with_depth: bool


@dataclass
class DetectSummary:
    source: Path
    output: Path
    frames: int = 0
    frames_with_depth: int = 0
    detections: int = 0
    classes: Counter[str] = field(default_factory=Counter)
    copied: int = 0  # source messages written unchanged
    replaced: int = 0  # source detections left out
    detector_s: float = 0.0

    @property
    def ms_per_frame(self) -> float:
        return 1000.0 * self.detector_s / self.frames if self.frames else 0.0


def require_images(reader: LogReader, topics: DetectTopics = DetectTopics()) -> int:
    """The number of colour images in the log; an error when there are none."""
    count = sum(t.count for t in reader.topics() if t.topic == topics.color)
    if not count:
        raise ReplayError(f"{reader.path}: no colour images on {topics.color} to detect on")
    return count


def colour_image(message: LogMessage, origin: str) -> npt.NDArray[np.uint8]:
    """The image as RGB (rgb8 as is, bgr8 reordered, mono8 repeated)."""
    try:
        pixels = c.image_from_msg(message.message)
    except MessageError as err:
        raise ReplayError(f"{origin}: {message.topic} at {message.log_time_ns}: {err}") from None
    encoding = str(message.message.encoding)
    if encoding == c.ImageEncoding.RGB8:
        return np.ascontiguousarray(pixels)
    if encoding == c.ImageEncoding.BGR8:
        return np.ascontiguousarray(pixels[:, :, ::-1])
    if encoding == c.ImageEncoding.MONO8:
        return np.ascontiguousarray(np.repeat(pixels[:, :, None], 3, axis=2))
    raise ReplayError(f"{origin}: {message.topic} is {encoding}; detectors take rgb8, bgr8 or "
                      "mono8 colour images")


def depth_image(message: LogMessage, shape: tuple[int, int], origin: str) -> npt.NDArray[np.uint16]:
    """16UC1 millimetres at the colour image's size (nearest neighbour where the sizes differ)."""
    try:
        pixels = c.image_from_msg(message.message)
    except MessageError as err:
        raise ReplayError(f"{origin}: {message.topic} at {message.log_time_ns}: {err}") from None
    encoding = str(message.message.encoding)
    if encoding in (c.ImageEncoding.TYPE_16UC1, c.ImageEncoding.MONO16):
        depth = pixels.astype(np.uint16, copy=False)
    elif encoding == c.ImageEncoding.TYPE_32FC1:
        depth = c.depth_to_millimetres(pixels, 0.001, 65.535)
    else:
        raise ReplayError(f"{origin}: {message.topic} is {encoding}; depth must be 16UC1 "
                          "millimetres or 32FC1 metres")
    if depth.shape != shape:
        import cv2

        depth = np.asarray(cv2.resize(depth, (shape[1], shape[0]),
                                      interpolation=cv2.INTER_NEAREST), dtype=np.uint16)
    return np.ascontiguousarray(depth)


def _stamp(message: LogMessage) -> int:
    return c.time_from_msg(message.message.header.stamp)


def _frames(reader: LogReader, topics: DetectTopics,
            max_offset_ns: int) -> Iterator[tuple[LogMessage, CameraFrame, bool]]:
    """Each colour image as a camera frame with the nearest depth within ``max_offset_ns``,
    in log order. A colour image waits until a depth image stamped at or after it arrives (no
    later one can be nearer, depth stamps being monotonic), a colour image a second newer
    arrives (its depth is not coming), or the log ends."""
    origin = str(reader.path)
    present = {t.topic for t in reader.topics()}
    intrinsics = None
    if topics.camera_info in present:
        for first in reader.messages([topics.camera_info]):  # frames before it use the first
            intrinsics = c.camera_info_from_msg(first.message)
            break
    pending: deque[tuple[LogMessage, int, c.Intrinsics | None]] = deque()
    depths: deque[tuple[int, LogMessage]] = deque(maxlen=MAX_BUFFERED_DEPTH)
    latest_depth: int | None = None
    latest_colour: int | None = None

    def frame_of(colour: LogMessage, stamp: int,
                 k: c.Intrinsics | None) -> tuple[LogMessage, CameraFrame, bool]:
        rgb = colour_image(colour, origin)
        shape = (rgb.shape[0], rgb.shape[1])
        nearest = min(depths, key=lambda d: abs(d[0] - stamp), default=None)
        depth = None
        if k is not None and nearest is not None and abs(nearest[0] - stamp) <= max_offset_ns:
            depth = depth_image(nearest[1], shape, origin)
        frame = CameraFrame(stamp, k or _NO_INTRINSICS, rgb,
                            depth if depth is not None else np.zeros(shape, np.uint16))
        return colour, frame, depth is not None

    wanted = [t for t in (topics.color, topics.depth, topics.camera_info) if t in present]
    for message in reader.messages(wanted):
        if message.topic == topics.camera_info:
            intrinsics = c.camera_info_from_msg(message.message)
        elif message.topic == topics.depth:
            latest_depth = _stamp(message)
            depths.append((latest_depth, message))
        else:
            latest_colour = _stamp(message)
            pending.append((message, latest_colour, intrinsics))
        while pending and ((latest_depth is not None and latest_depth >= pending[0][1])
                           or (latest_colour is not None
                               and latest_colour - pending[0][1] > DEPTH_WAIT_NS)):
            yield frame_of(*pending.popleft())
        # Depth older than every colour image to come, by more than the tolerance, is no use.
        horizon = pending[0][1] if pending else latest_colour
        while horizon is not None and len(depths) > 1 and depths[0][0] < horizon - max_offset_ns:
            depths.popleft()
    while pending:
        yield frame_of(*pending.popleft())


def run_detector(reader: LogReader, detector: Detector, topics: DetectTopics = DetectTopics(),
                 max_depth_offset_s: float = DEFAULT_MAX_DEPTH_OFFSET_S,
                 progress: Callable[[int], None] | None = None,
                 summary: DetectSummary | None = None) -> list[NewDetections]:
    """The detector's output for every colour image of the log, in log order."""
    if detector.needs_instances:
        raise ReplayError(f"the {detector.kind.value} detector needs the simulator's instance "
                          "masks; objnav detect runs learned detectors")
    require_images(reader, topics)
    results = []
    for colour, frame, with_depth in _frames(reader, topics, round(max_depth_offset_s * NS_PER_S)):
        started = time.perf_counter()
        found = tuple(detector.detect(frame))
        if summary is not None:
            summary.detector_s += time.perf_counter() - started
            summary.frames += 1
            summary.frames_with_depth += with_depth
            summary.detections += len(found)
            summary.classes.update(d.class_name for d in found)
        results.append(NewDetections(colour.log_time_ns, frame.stamp_ns,
                                     str(colour.message.header.frame_id), found, with_depth))
        if progress is not None:
            progress(1)
    return results


def check_destination(path: Path, reader: LogReader, *, overwrite: bool) -> None:
    check_output(path, overwrite=overwrite)
    if path.exists() and path.resolve() == reader.path.resolve():
        raise ReplayError(f"{path}: is the source log; write the new log to another file")


class CopyWriter(ForeignTypesWriter):
    """The log writer, declaring topics of types objnav does not know (an import keeps them as
    they were) with the source log's own schema, byte for byte."""

    def __init__(self, path: Path, foreign: Mapping[str, Schema], options: WriterOptions) -> None:
        super().__init__(path, options, overwrite=True)
        self._foreign = dict(foreign)

    def is_foreign(self, msgtype: str) -> bool:
        return msgtype in self._foreign

    def foreign_schema(self, topic: str, msgtype: str) -> ForeignSchema:
        schema = self._foreign[msgtype]
        return ForeignSchema(schema.name, schema.encoding, schema.data)


def foreign_schemas(reader: LogReader, topics: DetectTopics) -> dict[str, Schema]:
    """The schemas of the log's types objnav does not know, by type name; an error for one
    that carries no definition to copy."""
    known = typestore().fielddefs
    foreign: dict[str, Schema] = {}
    for channel in sorted(reader.index.channels.values(), key=lambda ch: ch.id):
        schema = reader.index.schemas.get(channel.schema_id)
        if channel.topic in (topics.detections, topics.annotations) or schema is None:
            continue
        msgtype = normalise_type_name(schema.name)
        if msgtype in known or msgtype in foreign:
            continue
        if not schema.data:
            raise ReplayError(f"{reader.path}: topic {channel.topic} carries {schema.name}, which "
                              "objnav does not know and the log does not define, so it cannot be "
                              "copied")
        foreign[msgtype] = schema
    return foreign


def _run_metadata(reader: LogReader, provenance: Mapping[str, str]) -> tuple[RunMetadata,
                                                                             dict[str, str]]:
    record = reader.metadata().get(RUN_METADATA)
    run = reader.run_metadata() or RunMetadata(seed=0, source="detect")
    versions = RunMetadata.versions_in(record) if record is not None else software_versions()
    extra = dict(run.extra)
    extra.update({f"detect.{key}": value for key, value in provenance.items()})
    return dataclasses.replace(run, extra=extra), versions


def write_detected(path: Path, reader: LogReader, results: list[NewDetections],
                   provenance: Mapping[str, str], *, overwrite: bool = False,
                   topics: DetectTopics = DetectTopics(),
                   summary: DetectSummary | None = None) -> None:
    """The source log with its detections replaced by ``results``, written beside ``path`` and
    renamed into place once complete."""
    check_destination(path, reader, overwrite=overwrite)
    foreign = foreign_schemas(reader, topics)
    run, versions = _run_metadata(reader, {
        **provenance, "source": str(reader.path), "source_sha256": file_sha256(reader.path),
        "frames": str(len(results))})
    temporary = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with CopyWriter(temporary, foreign, WriterOptions(fsync_on_close=True)) as writer:
            for attachment in reader.attachments():
                writer.attach(Attachment(attachment.name, attachment.media_type,
                                         bytes(attachment.data), attachment.log_time,
                                         attachment.create_time))
            for name, record in reader.metadata().items():
                if name != RUN_METADATA:
                    writer.add_metadata(name, record)
            writer.add_run_metadata(run, versions)
            queue = deque(sorted(results, key=lambda r: r.log_time_ns))

            def write_until(log_time_ns: int | None) -> None:
                while queue and (log_time_ns is None or queue[0].log_time_ns < log_time_ns):
                    new = queue.popleft()
                    detections = c.detections_to_msg(list(new.detections), new.stamp_ns,
                                                     new.frame_id)
                    writer.write(topics.detections, detections, new.log_time_ns)
                    writer.write(topics.annotations, annotations_msg(detections), new.log_time_ns)

            for message in reader.raw_messages():
                write_until(message.log_time_ns)
                if message.topic == topics.annotations:
                    continue  # drawn from the old detections
                if message.topic == topics.detections:
                    if summary is not None:
                        summary.replaced += 1
                    continue
                writer.write_serialized(message.topic, normalise_type_name(message.msgtype),
                                        message.data, message.log_time_ns, message.publish_time_ns)
                if summary is not None:
                    summary.copied += 1
            write_until(None)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        raise


def detect_log(reader: LogReader, output: Path, detector: Detector,
               provenance: Mapping[str, str], *, overwrite: bool = False,
               topics: DetectTopics = DetectTopics(),
               max_depth_offset_s: float = DEFAULT_MAX_DEPTH_OFFSET_S,
               progress: Callable[[int], None] | None = None) -> DetectSummary:
    """Detect on every colour image of ``reader``'s log and write the new log to ``output``."""
    check_destination(output, reader, overwrite=overwrite)
    foreign_schemas(reader, topics)
    summary = DetectSummary(reader.path, output)
    results = run_detector(reader, detector, topics, max_depth_offset_s, progress, summary)
    write_detected(output, reader, results, provenance, overwrite=overwrite, topics=topics,
                   summary=summary)
    return summary

