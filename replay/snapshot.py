"""Snapshots of a replay's state, so that a replay from time T need not re-run everything before T.

A snapshot is the brain (and the feeder that turns logged messages into its inputs) as it stood
after every input logged before the snapshot's time, pickled. Most of the brain is plain Python
and numpy, which pickles as it is; three kinds of object do not, and are rebuilt exactly:

- OpenCV's ORB extractor and brute-force matcher (``cv2`` objects have no pickle support). Both
  are stateless between calls (the matcher is never trained; matching is given its train set),
  so the visual odometry is rebuilt by its own constructor with the saved state put back, and
  creates its extractor again on the next frame with the same parameters, as on its first.
- The OctoMap octree (pyoctomap, a C++ object): saved in OctoMap's full ``.ot`` format, which
  keeps every node's log-odds as stored (``.bt`` would keep only occupied / free), and read
  back with the same sensor-model parameters.
- Decoded messages still waiting in the brain (an image whose pair has not come): their classes
  are generated per log schema at run time; they are saved as their fields and restored as
  plain namespaces with the same attributes.

Objects that are rebuilt with the brain anyway — a learned detector (a torch module), logged
detections, the semantic model — are not stored but referred to by name and supplied on load.

A file is a header line (JSON: the source log's SHA-256, a key of what the brain was built
from, the time) and the pickle. Pickles run code when loaded: load only snapshots you wrote.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import io
import json
import os
import pickle
import tempfile
import types
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from replay.errors import ReplayError

MAGIC = b"objnav-snapshot\n"
SNAPSHOT_FORMAT = 1
SUFFIX = ".snapshot"


class SnapshotError(ReplayError):
    """A snapshot that cannot be written or read."""


@dataclass(frozen=True)
class SnapshotHeader:
    source_sha256: str  # of the log the replay read
    brain_key: str  # SHA-256 of what the brain was built from (configuration, changes, nodes)
    time_ns: int  # the state after every input logged before this time
    inputs: int  # inputs fed up to then
    format: int = SNAPSHOT_FORMAT

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str, origin: str) -> SnapshotHeader:
        try:
            values = json.loads(text)
            header = cls(**values)
        except (json.JSONDecodeError, TypeError) as err:
            raise SnapshotError(f"{origin}: not a snapshot header: {err}") from None
        if header.format != SNAPSHOT_FORMAT:
            raise SnapshotError(f"{origin}: snapshot format {header.format}; this objnav reads "
                                f"format {SNAPSHOT_FORMAT}")
        return header


@functools.cache
def code_fingerprint() -> str:
    """A hash of the brain's code (the objnav package and the real-run brain): a snapshot taken
    by other code would resume a state this code never reaches."""
    import objnav

    digest = hashlib.sha256()
    roots = [Path(objnav.__file__).parent, Path(__file__).with_name("realrun.py")]
    files = sorted(p for root in roots for p in ([root] if root.is_file() else root.rglob("*.py")))
    for path in files:
        digest.update(path.relative_to(roots[0].parent).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def brain_key(description: Mapping[str, Any]) -> str:
    """A key for what a brain was built from, and by which code: two replays with equal keys
    build equal brains."""
    keyed = {"code": code_fingerprint(), **description}
    return hashlib.sha256(json.dumps(keyed, sort_keys=True).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# --- what pickles, and what is rebuilt ----------------------------------------------------------

def _restore_odometry(config: Any, state: dict[str, Any]) -> Any:
    from objnav.slam import RgbdOdometry

    odometry = RgbdOdometry(config)
    for name, value in state.items():
        setattr(odometry, name, value)
    return odometry


def _restore_octree(data: bytes, parameters: dict[str, float]) -> Any:
    import pyoctomap

    # pyoctomap reads the full format from files only.
    with tempfile.TemporaryDirectory(prefix="objnav-octree-") as folder:
        path = Path(folder) / "tree.ot"
        path.write_bytes(data)
        tree = pyoctomap.OcTree(0.1).read(str(path))
    if tree is None:
        raise SnapshotError("the snapshot's octree does not read back")
    tree.setProbHit(parameters["prob_hit"])
    tree.setProbMiss(parameters["prob_miss"])
    tree.setClampingThresMin(parameters["clamping_min"])
    tree.setClampingThresMax(parameters["clamping_max"])
    tree.setOccupancyThres(parameters["occupancy"])
    return tree


def _restore_message(msgtype: str, fields: dict[str, Any]) -> Any:
    message = types.SimpleNamespace(**fields)
    message.__msgtype__ = msgtype
    return message


def _is_cv2(value: Any) -> bool:
    return type(value).__module__.split(".")[0] == "cv2"


class _StatePickler(pickle.Pickler):
    def __init__(self, file: io.BytesIO, externals: Mapping[str, Any]) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._names = {id(value): name for name, value in externals.items() if value is not None}
        from objnav.slam import RgbdOdometry

        self._odometry_type = RgbdOdometry

    def persistent_id(self, obj: Any) -> str | None:
        return self._names.get(id(obj))

    def reducer_override(self, obj: Any) -> Any:
        kind = type(obj)
        if kind is self._odometry_type:
            state = {k: v for k, v in vars(obj).items() if not _is_cv2(v)}
            return _restore_odometry, (obj.config, state)
        module = kind.__module__
        if module.startswith("pyoctomap") and kind.__name__ == "OcTree":
            data = obj.write()
            if not isinstance(data, bytes):
                raise SnapshotError("pyoctomap could not serialise the octree")
            return _restore_octree, (data, {
                "prob_hit": obj.getProbHit(), "prob_miss": obj.getProbMiss(),
                "clamping_min": obj.getClampingThresMin(), "clamping_max": obj.getClampingThresMax(),
                "occupancy": obj.getOccupancyThres()})
        if module == "rosbags.usertypes" and dataclasses.is_dataclass(obj):
            return _restore_message, (str(kind.__msgtype__),  # type: ignore[attr-defined]
                                      {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)})
        return NotImplemented


class _StateUnpickler(pickle.Unpickler):
    def __init__(self, file: io.BytesIO, externals: Mapping[str, Any], origin: str) -> None:
        super().__init__(file)
        self._externals = externals
        self._origin = origin

    def persistent_load(self, pid: Any) -> Any:
        if pid not in self._externals:
            raise SnapshotError(f"{self._origin}: refers to {pid!r}, which this replay does not "
                                "rebuild")
        return self._externals[pid]


def dumps_state(state: Any, externals: Mapping[str, Any]) -> bytes:
    buffer = io.BytesIO()
    try:
        _StatePickler(buffer, externals).dump(state)
    except (pickle.PicklingError, TypeError, AttributeError) as err:
        raise SnapshotError(f"the replay's state does not pickle ({err}); replay from the start "
                            "instead (--start without --snapshots)") from None
    return buffer.getvalue()


def loads_state(data: bytes, externals: Mapping[str, Any], origin: str) -> Any:
    try:
        return _StateUnpickler(io.BytesIO(data), externals, origin).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError) as err:
        raise SnapshotError(f"{origin}: the snapshot does not load: {err}") from None


# --- files --------------------------------------------------------------------------------------

def snapshot_name(header: SnapshotHeader) -> str:
    return f"{header.source_sha256[:16]}-{header.brain_key[:16]}-{header.time_ns}{SUFFIX}"


def write_snapshot(folder: Path, header: SnapshotHeader, state: Any,
                   externals: Mapping[str, Any]) -> Path:
    """The snapshot file in ``folder``, written beside its name and renamed into place. A file of
    the same name holds the same state (same log, same brain, same time) and is left as it is."""
    path = folder / snapshot_name(header)
    if path.exists():
        return path
    payload = dumps_state(state, externals)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with open(temporary, "wb") as stream:
            stream.write(MAGIC)
            stream.write(header.to_json().encode() + b"\n")
            stream.write(payload)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        raise
    return path


def _read_head(stream: io.BufferedReader, path: Path) -> SnapshotHeader:
    if stream.read(len(MAGIC)) != MAGIC:
        raise SnapshotError(f"{path}: not an objnav snapshot")
    return SnapshotHeader.from_json(stream.readline().decode("utf-8", "replace"), str(path))


def read_header(path: Path) -> SnapshotHeader:
    try:
        with open(path, "rb") as stream:
            return _read_head(stream, path)
    except OSError as err:
        raise SnapshotError(f"{path}: cannot read: {err.strerror}") from None


def read_snapshot(path: Path, externals: Mapping[str, Any]) -> tuple[SnapshotHeader, Any]:
    try:
        with open(path, "rb") as stream:
            header = _read_head(stream, path)
            return header, loads_state(stream.read(), externals, str(path))
    except OSError as err:
        raise SnapshotError(f"{path}: cannot read: {err.strerror}") from None


def snapshots_in(folder: Path, source_sha256: str, key: str) -> Iterator[tuple[Path, SnapshotHeader]]:
    """The snapshots in ``folder`` of this log and this brain (others are skipped)."""
    if not folder.is_dir():
        raise SnapshotError(f"{folder}: no such snapshot folder")
    for path in sorted(folder.glob(f"*{SUFFIX}")):
        try:
            header = read_header(path)
        except SnapshotError:
            continue  # not ours, or cut short: a snapshot is only ever a shortcut
        if header.source_sha256 == source_sha256 and header.brain_key == key:
            yield path, header


def latest_before(folder: Path, source_sha256: str, key: str,
                  time_ns: int) -> tuple[Path, SnapshotHeader] | None:
    """The newest snapshot at or before ``time_ns``."""
    usable = [(h.time_ns, p, h) for p, h in snapshots_in(folder, source_sha256, key)
              if h.time_ns <= time_ns]
    if not usable:
        return None
    _, path, header = max(usable, key=lambda item: (item[0], str(item[1])))
    return path, header


__all__ = ["SnapshotError", "SnapshotHeader", "brain_key", "dumps_state", "file_sha256",
           "latest_before", "loads_state", "read_header", "read_snapshot", "snapshots_in",
           "write_snapshot"]
