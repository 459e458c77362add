"""Where an import or export writes: checked up front, written beside the destination and renamed
into place only when complete, so a failed run leaves nothing behind."""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path

from rosbags.typesys.store import Typestore

from objnav import outputs
from objnav.messages.typestore import typestore as objnav_typestore
from recorders.bags.errors import BagError
from recorders.logwriter import WriterOptions
from recorders.logwriter.writer import SCHEMA_ENCODING, ForeignSchema, ForeignTypesWriter, WriterError


def check_output(path: Path, *, overwrite: bool, inputs: Sequence[Path] = (),
                 directory: bool = False) -> None:
    """The one output rule (``objnav.outputs``) with the import's errors; a directory output
    (an exported bag) replaces only a ROS 2 bag or an empty folder."""
    try:
        outputs.check_output(path, overwrite=overwrite, inputs=inputs, directory=directory)
    except outputs.OutputError as err:
        raise BagError(str(err)) from None
    if directory and path.is_dir() and not (path / "metadata.yaml").is_file() and any(path.iterdir()):
        raise BagError(f"{path}: exists and is no ROS 2 bag; not replacing it")


def partial_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.partial")


def replace_directory(source: Path, destination: Path) -> None:
    """Move the finished directory ``source`` to ``destination``, replacing an old one."""
    old: Path | None = None
    if destination.exists():
        old = destination.with_name(f".{destination.name}.{os.getpid()}.old")
        os.replace(destination, old)
    os.replace(source, destination)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


class ImportWriter(ForeignTypesWriter):
    """The objnav log writer with the import's own typestore: objnav's types plus the foreign
    types of kept topics, whose schemas come from the bags' definitions."""

    def __init__(self, path: Path, store: Typestore, options: WriterOptions | None = None) -> None:
        super().__init__(path, options, overwrite=False)
        self._store = store
        self._objnav_types = frozenset(objnav_typestore().fielddefs)

    def is_foreign(self, msgtype: str) -> bool:
        return msgtype not in self._objnav_types

    def foreign_schema(self, topic: str, msgtype: str) -> ForeignSchema:
        # A type objnav does not know: the schema is the definition the import registered.
        try:
            text, _ = self._store.generate_msgdef(msgtype, ros_version=2)
        except Exception as err:  # a type rosbags cannot render as ros2msg
            raise WriterError(f"{self.path}: topic {topic}: {err}") from None
        return ForeignSchema(msgtype, SCHEMA_ENCODING, text.encode())


@contextlib.contextmanager
def atomic_log(path: Path, store: Typestore, options: WriterOptions | None = None) -> Iterator[
        ImportWriter]:
    """An ImportWriter on a partial file that becomes ``path`` only if the block succeeds."""
    temporary = partial_path(path)
    with contextlib.suppress(FileNotFoundError):
        temporary.unlink()
    writer = ImportWriter(temporary, store, options)
    try:
        yield writer
        writer.close()
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(Exception):
            writer.close()
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        raise
