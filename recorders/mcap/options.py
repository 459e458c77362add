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


@dataclass(frozen=True)
class WriterOptions:
    compression: Compression = DEFAULT_COMPRESSION
    chunk_size: int = DEFAULT_CHUNK_SIZE
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S
    # fsync costs a disk round trip; without it a killed process still loses nothing the OS
    # was handed (only a power cut can), which is what ros2 bag record does as well.
    fsync_on_flush: bool = False
    fsync_on_close: bool = False

    def __post_init__(self) -> None:
        if self.chunk_size <= 0:
            raise ValueError(f"chunk size must be positive, got {self.chunk_size}")
        if self.flush_interval_s <= 0:
            raise ValueError(f"flush interval must be positive, got {self.flush_interval_s}")
