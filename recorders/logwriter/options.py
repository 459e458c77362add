"""How the log writer chunks, compresses and flushes."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from mcap.writer import CompressionType


class Compression(StrEnum):
    ZSTD = "zstd"
    LZ4 = "lz4"
    NONE = "none"

    @property
    def mcap_type(self) -> CompressionType:
        return {
            Compression.ZSTD: CompressionType.ZSTD,
            Compression.LZ4: CompressionType.LZ4,
            Compression.NONE: CompressionType.NONE,
        }[self]


# Chosen from `objnav bench log` (see docs/architecture.md, "Log writer defaults").
DEFAULT_COMPRESSION = Compression.ZSTD
DEFAULT_CHUNK_SIZE = 4 * 1024 * 1024
# A chunk is closed and flushed to the OS at least this often (log time), which bounds what a
# killed recorder loses.
DEFAULT_FLUSH_INTERVAL_S = 1.0
# Bounds of what the options accept (a chunk larger than this would be held in memory).
MAX_CHUNK_SIZE = 1024**3
MAX_FLUSH_INTERVAL_S = 3600.0


@dataclass(frozen=True)
class WriterOptions:
    compression: Compression = DEFAULT_COMPRESSION
    chunk_size: int = DEFAULT_CHUNK_SIZE
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S
    # fsync costs a disk round trip; without it a killed process still loses nothing the OS
    # was handed (only a power cut can), which is what ros2 bag record does as well.
    fsync_on_flush: bool = False
    fsync_on_close: bool = False
    # Live recorders only: also close a chunk after ``flush_interval_s`` of wall time, so that a
    # slow stream still reaches the disk. Chunk boundaries then depend on the machine's speed,
    # so every deterministic writer (sim episodes, replays, imports) chunks on log time alone.
    wall_clock_flush: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.chunk_size <= MAX_CHUNK_SIZE:
            raise ValueError(f"chunk size must be in 1..{MAX_CHUNK_SIZE} bytes, got "
                             f"{self.chunk_size}")
        if not 0 < self.flush_interval_s <= MAX_FLUSH_INTERVAL_S:
            raise ValueError(f"flush interval must be in (0, {MAX_FLUSH_INTERVAL_S:g}] s, got "
                             f"{self.flush_interval_s}")
