"""Derived files are written beside their destination and renamed into place when complete."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from replay.errors import ReplayError


def check_output(path: Path, *, overwrite: bool) -> None:
    """Refuse an output path that cannot or must not be written."""
    if path.is_dir():
        raise ReplayError(f"{path}: is a directory")
    if path.exists() and not overwrite:
        raise ReplayError(f"{path}: exists (use --force to overwrite)")
    if not path.parent.exists():
        raise ReplayError(f"{path}: folder {path.parent} does not exist")


@contextlib.contextmanager
def atomic_output(path: Path, *, overwrite: bool) -> Iterator[IO[bytes]]:
    """A binary stream whose content appears at ``path`` only if the block succeeds."""
    check_output(path, overwrite=overwrite)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with open(temporary, "wb") as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        raise
