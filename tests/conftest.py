"""Shared fixtures: small logs made on the spot, seeded."""

from __future__ import annotations

from pathlib import Path

import pytest

from recorders.logwriter import LogWriter, WriterOptions
from recorders.synthetic import SyntheticConfig, record_synthetic

SMALL = SyntheticConfig(duration_s=2.0, camera_rate_hz=10.0, odom_rate_hz=30.0, width=64,
                        height=48, seed=7)


def write_synthetic(path: Path, config: SyntheticConfig = SMALL,
                    options: WriterOptions | None = None) -> int:
    with LogWriter(path, options or WriterOptions(chunk_size=64 * 1024)) as writer:
        return record_synthetic(writer, config)


@pytest.fixture
def synthetic_log(tmp_path: Path) -> Path:
    path = tmp_path / "run.mcap"
    write_synthetic(path)
    return path


@pytest.fixture
def truncated_log(tmp_path: Path, synthetic_log: Path) -> Path:
    """The synthetic log cut in the middle of its data section."""
    data = synthetic_log.read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: int(len(data) * 0.6)])
    return path
