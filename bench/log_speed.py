"""`objnav bench log`: the log layer measured against the bare mcap Writer and a raw write.

Everything is measured in one run on one machine, so the ratios hold whatever the machine.
"""

from __future__ import annotations

import os
import random
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.writer import Writer
from tqdm import tqdm

from objnav.messages import Topic, msgdef
from objnav.messages import convert as c
from objnav.messages.typestore import typestore
from objnav.paths import datasets_dir
from recorders.logwriter import DEFAULT_COMPRESSION, Compression, LogWriter, WriterOptions
from replay.errors import ReplayError
from replay.reader import LogReader

NS_PER_S = 1_000_000_000
RATE_HZ = 30
WIDTH, HEIGHT = 640, 480
DISTINCT_FRAMES = 30
START_NS = 1_700_000_000 * NS_PER_S

TARGET_OVERHEAD = 1.20
TARGET_CPU_FRACTION = 0.25
TARGET_SEEK_S = 0.050


@dataclass(frozen=True)
class LogBenchConfig:
    seconds: float = 10.0
    seek_log_mb: int = 1024
    seeks: int = 50
    directory: Path | None = None
    seed: int = 0


@dataclass(frozen=True)
class StreamItem:
    topic: str
    msgtype: str
    message: Any
    data: bytes


@dataclass
class WriteRow:
    compression: Compression
    raw_s: float
    bare_s: float
    ours_s: float
    ours_cpu_s: float
    stored_bytes: int

    @property
    def overhead(self) -> float:
        return self.ours_s / self.bare_s


@dataclass
class LogBenchResult:
    stream_bytes_per_s: float
    seconds: float
    rows: list[WriteRow] = field(default_factory=list)
    read_raw_mb_s: float = 0.0
    read_decoded_mb_s: float = 0.0
    seek_log_bytes: int = 0
    open_s: float = 0.0
    warm_seeks_s: list[float] = field(default_factory=list)
    cold_seeks_s: list[float] = field(default_factory=list)

    @property
    def default_row(self) -> WriteRow:
        return next(r for r in self.rows if r.compression is DEFAULT_COMPRESSION)

    @property
    def cpu_fraction(self) -> float:
        return self.default_row.ours_cpu_s / self.seconds

    @property
    def worst_seek_s(self) -> float:
        return max(self.warm_seeks_s + self.cold_seeks_s)

    @property
    def targets_met(self) -> bool:
        return (self.default_row.overhead <= TARGET_OVERHEAD
                and self.cpu_fraction <= TARGET_CPU_FRACTION
                and self.worst_seek_s <= TARGET_SEEK_S)

    def report(self) -> str:
        mb = 1e6
        stream_mb = self.stream_bytes_per_s / mb
        lines = [
            f"objnav bench log: {WIDTH}x{HEIGHT} RGB-D at {RATE_HZ} Hz plus small topics, "
            f"{stream_mb:.1f} MB/s, {self.seconds:.0f} s of stream per measurement",
            "",
            "| compression | raw write MB/s | bare mcap MB/s | objnav MB/s | objnav / bare time "
            "| CPU at 30 Hz (one core) | size ratio |",
            "|---|---|---|---|---|---|---|",
        ]
        total = self.stream_bytes_per_s * self.seconds
        for row in self.rows:
            mark = " (default)" if row.compression is DEFAULT_COMPRESSION else ""
            lines.append(
                f"| {row.compression.value}{mark} | {total / row.raw_s / mb:.0f} | "
                f"{total / row.bare_s / mb:.0f} | {total / row.ours_s / mb:.0f} | "
                f"{row.overhead:.3f} | {row.ours_cpu_s / self.seconds:.1%} | "
                f"{total / row.stored_bytes:.2f} |")
        warm = sorted(self.warm_seeks_s)
        cold = sorted(self.cold_seeks_s)
        lines += [
            "",
            f"read: {self.read_raw_mb_s:.0f} MB/s raw, {self.read_decoded_mb_s:.0f} MB/s decoded",
            f"seek in a {self.seek_log_bytes / mb:.0f} MB log (open {self.open_s * 1e3:.1f} ms): "
            f"warm cache median {statistics.median(warm) * 1e3:.1f} ms, max "
            f"{warm[-1] * 1e3:.1f} ms; cold cache median {statistics.median(cold) * 1e3:.1f} ms, "
            f"max {cold[-1] * 1e3:.1f} ms",
            "",
            "targets:",
            f"  objnav / bare mcap Writer time <= {TARGET_OVERHEAD:.2f}: "
            f"{self.default_row.overhead:.3f} {_verdict(self.default_row.overhead <= TARGET_OVERHEAD)}",
            f"  CPU recording the stream with {DEFAULT_COMPRESSION.value} <= "
            f"{TARGET_CPU_FRACTION:.0%} of one core: {self.cpu_fraction:.1%} "
            f"{_verdict(self.cpu_fraction <= TARGET_CPU_FRACTION)}",
            f"  seek <= {TARGET_SEEK_S * 1e3:.0f} ms: worst {self.worst_seek_s * 1e3:.1f} ms "
            f"{_verdict(self.worst_seek_s <= TARGET_SEEK_S)}",
        ]
        return "\n".join(lines)


def _verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def real_frames(seed: int) -> list[tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint16]]]:
    """DISTINCT_FRAMES 640x480 RGB-D frames made from the two real TUM frames in datasets/.

    Each is one of the two frames shifted by a few pixels, with fresh sensor noise, so that no
    two frames share bytes: the compressor sees what a real camera gives it.
    """
    import cv2

    folder = datasets_dir() / "tum-fr1_desk-pair"
    sources = []
    for stem in ("1", "2"):
        rgb = cv2.imread(str(folder / f"{stem}.png"), cv2.IMREAD_COLOR)
        depth = cv2.imread(str(folder / f"{stem}_depth.png"), cv2.IMREAD_UNCHANGED)
        if rgb is None or depth is None:
            raise ReplayError(f"{folder}: cannot read the benchmark frames")
        depth_mm = (depth.astype(np.float64) / 5.0).astype(np.uint16)  # TUM: 5000 per metre
        sources.append((cv2.cvtColor(rgb, cv2.COLOR_BGR2RGB), depth_mm))
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(DISTINCT_FRAMES):
        rgb, depth = sources[i % 2]
        shift = int(rng.integers(-8, 9))
        noise = np.asarray(rng.normal(0, 1.5, rgb.shape)).astype(np.int16)
        noisy = np.roll(rgb, shift, axis=1).astype(np.int16) + noise
        depth_noise = np.asarray(rng.normal(0, 2.0, depth.shape)).astype(np.int32)
        noisy_depth = np.where(depth > 0, np.roll(depth, shift, axis=1).astype(np.int32) + depth_noise, 0)
        frames.append((np.clip(noisy, 0, 255).astype(np.uint8),
                       np.clip(noisy_depth, 0, 65535).astype(np.uint16)))
    return frames


def build_stream(seed: int) -> list[list[StreamItem]]:
    """DISTINCT_FRAMES ticks of the 30 Hz stream, each the messages of one tick."""
    intrinsics = c.Intrinsics(WIDTH, HEIGHT, 520.9, 521.0, 325.1, 249.7)
    store = typestore()
    ticks = []
    for i, (rgb, depth_mm) in enumerate(real_frames(seed)):
        t = START_NS + i * NS_PER_S // RATE_HZ
        yaw = i * 0.05
        pose = c.Pose.from_xy_yaw(0.01 * i, 0.0, yaw)
        detections = [c.Detection("cup", 0.9, (10.0, 20.0, 60.0, 80.0), "1")]
        messages = [
            (Topic.COLOR_IMAGE, c.image_to_msg(rgb, c.ImageEncoding.RGB8, t, "camera")),
            (Topic.DEPTH_IMAGE, c.image_to_msg(depth_mm, c.ImageEncoding.TYPE_16UC1, t, "camera")),
            (Topic.CAMERA_INFO, c.camera_info_to_msg(intrinsics, t, "camera")),
            (Topic.ODOM, c.odometry_to_msg(c.Odometry(t, pose))),
            (Topic.GROUND_TRUTH_POSE, c.pose_stamped_to_msg(c.StampedPose(t, "map", pose))),
            (Topic.CMD_VEL, c.twist_to_msg(c.Velocity(0.2, 0.1))),
            (Topic.DETECTIONS, c.detections_to_msg(detections, t, "camera")),
        ]
        ticks.append([
            StreamItem(str(topic), m.__msgtype__, m, bytes(store.serialize_cdr(m, m.__msgtype__)))
            for topic, m in messages
        ])
    return ticks


def _timed(action: Callable[[], object]) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    action()
    return time.perf_counter() - wall, time.process_time() - cpu


def _tick_times(n_ticks: int) -> list[int]:
    return [START_NS + k * NS_PER_S // RATE_HZ for k in range(n_ticks)]


def _write_raw(path: Path, ticks: list[list[StreamItem]], n_ticks: int) -> None:
    with open(path, "wb", buffering=1024 * 1024) as f:
        for k in range(n_ticks):
            for item in ticks[k % len(ticks)]:
                f.write(item.data)
        f.flush()


def _write_bare(path: Path, ticks: list[list[StreamItem]], n_ticks: int,
                compression: Compression) -> None:
    with open(path, "wb", buffering=1024 * 1024) as f:
        writer = Writer(f, chunk_size=WriterOptions().chunk_size,
                        compression=compression.mcap_type)
        writer.start(profile="ros2", library="bench")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for item in ticks[0]:
            if item.msgtype not in schemas:
                schemas[item.msgtype] = writer.register_schema(
                    item.msgtype, "ros2msg", msgdef(item.msgtype).encode())
            channels[item.topic] = writer.register_channel(item.topic, "cdr",
                                                           schemas[item.msgtype])
        for k, t in enumerate(_tick_times(n_ticks)):
            for item in ticks[k % len(ticks)]:
                writer.add_message(channels[item.topic], t, item.data, t)
        writer.finish()
        f.flush()


def _write_ours(path: Path, ticks: list[list[StreamItem]], n_ticks: int,
                compression: Compression) -> None:
    with LogWriter(path, WriterOptions(compression=compression), overwrite=True) as writer:
        for k, t in enumerate(_tick_times(n_ticks)):
            for item in ticks[k % len(ticks)]:
                writer.write(item.topic, item.message, t)


def _drop_from_page_cache(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)


def _seek_once(reader: LogReader, t: int) -> float:
    start = time.perf_counter()
    first = next(reader.raw_messages(start_ns=t), None)
    elapsed = time.perf_counter() - start
    if first is None or first.log_time_ns < t:
        raise RuntimeError(f"seek to {t} returned {first}")
    return elapsed


def run_log_bench(config: LogBenchConfig) -> LogBenchResult:
    ticks = build_stream(config.seed)
    tick_bytes = sum(len(item.data) for item in ticks[0])
    n_ticks = int(config.seconds * RATE_HZ)
    result = LogBenchResult(stream_bytes_per_s=tick_bytes * RATE_HZ, seconds=config.seconds)
    with tempfile.TemporaryDirectory(prefix="objnav-bench-", dir=config.directory) as tmp:
        folder = Path(tmp)
        steps = tqdm(total=len(Compression) + 2, desc="bench log", unit="step", leave=False, disable=None)
        raw_s, _ = _timed(lambda: _write_raw(folder / "raw.bin", ticks, n_ticks))
        for compression in Compression:
            bare_path, ours_path = folder / "bare.mcap", folder / f"ours-{compression}.mcap"
            # Alternate and keep the best of three, so that neither side pays for a warm-up.
            bare_runs, ours_runs = [], []
            for _ in range(3):
                bare_runs.append(_timed(partial(_write_bare, bare_path, ticks, n_ticks,
                                                compression)))
                ours_runs.append(_timed(partial(_write_ours, ours_path, ticks, n_ticks,
                                                compression)))
            best_ours = min(ours_runs)
            result.rows.append(WriteRow(compression, raw_s, min(bare_runs)[0], best_ours[0],
                                        best_ours[1], ours_path.stat().st_size))
            steps.update()
        _measure_read(result, folder / f"ours-{DEFAULT_COMPRESSION}.mcap", tick_bytes * n_ticks)
        steps.update()
        _measure_seek(result, config, folder / "seek.mcap", ticks)
        steps.update()
        steps.close()
    return result


def _measure_read(result: LogBenchResult, path: Path, payload: int) -> None:
    with LogReader(path) as reader:
        wall, _ = _timed(lambda: sum(1 for _ in reader.raw_messages()))
        result.read_raw_mb_s = payload / wall / 1e6
        wall, _ = _timed(lambda: sum(1 for _ in reader.messages()))
        result.read_decoded_mb_s = payload / wall / 1e6


def _measure_seek(result: LogBenchResult, config: LogBenchConfig, path: Path,
                  ticks: list[list[StreamItem]]) -> None:
    target = config.seek_log_mb * 1024 * 1024
    progress = tqdm(total=config.seek_log_mb, desc="seek log", unit="MB", leave=False, disable=None)
    with LogWriter(path, overwrite=True) as writer:
        k = 0
        written = 0
        while written < target:
            t = START_NS + k * NS_PER_S // RATE_HZ
            for item in ticks[k % len(ticks)]:
                writer.write_serialized(item.topic, item.msgtype, item.data, t)
            k += 1
            if k % RATE_HZ == 0:
                now = path.stat().st_size
                progress.update((now - written) // (1024 * 1024))
                written = now
    progress.close()
    result.seek_log_bytes = path.stat().st_size
    rng = random.Random(config.seed)
    start = time.perf_counter()
    with LogReader(path) as reader:
        result.open_s = time.perf_counter() - start
        span = reader.index.end_ns - reader.index.start_ns
        times = [reader.index.start_ns + rng.randrange(span) for _ in range(config.seeks)]
        result.warm_seeks_s = [_seek_once(reader, t) for t in times]
    _drop_from_page_cache(path)
    with LogReader(path) as reader:
        result.cold_seeks_s = [_seek_once(reader, t) for t in times]


__all__ = ["LogBenchConfig", "LogBenchResult", "run_log_bench"]
