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
from, the time, the payload's SHA-256) and the pickle. A snapshot is data, never code: it is
read by an unpickler that resolves only an allow-list of names — the brain's own state classes
(listed, and any dataclass or enum of objnav's brain), numpy arrays and generators, a few
builtin containers and this module's rebuilders — so a forged file cannot call anything else
(``os.system``, ``eval``, ...). A snapshot that is damaged (checksum), cut short, forged or from
other code is passed over with a one-line warning; the replay rebuilds its state from the start.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import functools
import hashlib
import importlib
import io
import json
import logging
import pickle
import tempfile
import types
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from objnav.outputs import OutputExistsError, write_bytes
from replay.errors import ReplayError

MAGIC = b"objnav-snapshot\n"
# 3: the mapper holds its octree as _octree (filled when read) and may hold a band volume.
SNAPSHOT_FORMAT = 3
SUFFIX = ".snapshot"
MAX_HEADER_BYTES = 4096

log = logging.getLogger(__name__)

# The classes of the brain's state that are neither dataclasses nor enums (those of the brain's
# modules are allowed as such), by module. A class not here makes the snapshot unusable, never
# unsafe: it is passed over and the state rebuilt from the start.
STATE_CLASSES: dict[str, frozenset[str]] = {
    "objnav.brain": frozenset({"Brain"}),
    "objnav.mapping.band": frozenset({"BandVolume"}),
    "objnav.mapping.grid": frozenset({"MapGrid", "PassableGrid"}),
    "objnav.mapping.mapper": frozenset({"Mapper"}),
    "objnav.mapping.octree": frozenset({"OccupancyOctree"}),
    "objnav.perception.oracle": frozenset({"OracleDetector"}),
    "objnav.planning.fmm": frozenset({"FastMarchingPlanner"}),
    "objnav.policy.exploration": frozenset({"DepthMap"}),
    "objnav.policy.frontier": frozenset({"SemanticFrontierSearch"}),
    "objnav.policy.memory": frozenset({"ObjectMemory"}),
    "objnav.policy.navigation": frozenset({"Navigator", "SpotApproach", "TargetRule"}),
    "objnav.policy.oracle": frozenset({"OracleSearch", "SceneLocaliser"}),
    "objnav.policy.random_move": frozenset({"RandomMoves"}),
    "objnav.policy.random_search": frozenset({"RandomSearch"}),
    "objnav.policy.semantic_search": frozenset({"SemanticSearch"}),
    "objnav.policy.traversal": frozenset({"TraversalSearch", "WallGrid"}),
    "objnav.slam.odometry": frozenset({"Keyframe"}),
    "replay.rebuild": frozenset({"PassThrough"}),
    "replay.realrun": frozenset({"RealRunFeeder"}),
}
# Modules whose dataclasses and enums are plain data of the brain's state.
DATA_MODULE_PREFIXES = ("objnav.",)
DATA_MODULES = frozenset({"replay.changes", "replay.engine", "replay.modes", "replay.realrun",
                          "replay.rebuild"})
# What the brain's state needs from outside objnav: containers, numpy arrays and generators.
LIBRARY_NAMES = frozenset({
    ("builtins", "set"), ("builtins", "frozenset"), ("builtins", "complex"),
    ("builtins", "bytearray"), ("builtins", "slice"), ("builtins", "range"),
    ("collections", "deque"), ("collections", "OrderedDict"), ("collections", "Counter"),
    ("numpy", "dtype"), ("numpy", "ndarray"),
    ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"), ("numpy.core.multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"), ("numpy.core.numeric", "_frombuffer"),
    ("numpy.random._pickle", "__bit_generator_ctor"), ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pcg64", "PCG64"), ("numpy.random._generator", "Generator"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    ("replay.snapshot", "_restore_odometry"), ("replay.snapshot", "_restore_octree"),
    ("replay.snapshot", "_restore_message"),
})


class SnapshotError(ReplayError):
    """A snapshot that cannot be written or read."""


@dataclass(frozen=True)
class SnapshotHeader:
    source_sha256: str  # of the log the replay read
    brain_key: str  # SHA-256 of what the brain was built from (configuration, changes, nodes)
    time_ns: int  # the state after every input logged before this time
    inputs: int  # inputs fed up to then
    payload_sha256: str = ""  # of the pickle after the header line: damage shows before loading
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
        kinds = {"source_sha256": str, "brain_key": str, "time_ns": int, "inputs": int,
                 "payload_sha256": str, "format": int}
        wrong = [k for k, kind in kinds.items() if type(getattr(header, k)) is not kind]
        if wrong:
            raise SnapshotError(f"{origin}: not a snapshot header: {wrong[0]} is "
                                f"{getattr(header, wrong[0])!r}")
        if header.format != SNAPSHOT_FORMAT:
            raise SnapshotError(f"{origin}: snapshot format {header.format}; this objnav reads "
                                f"format {SNAPSHOT_FORMAT}")
        return header


@functools.cache
def code_fingerprint() -> str:
    """A hash of all code that shapes a replayed brain's state: the objnav package (the brain,
    its nodes and its factory) and replay (how a log's brain is rebuilt, changed and fed). A
    snapshot taken by other code would resume a state this code never reaches."""
    import objnav

    digest = hashlib.sha256()
    roots = [Path(objnav.__file__).parent, Path(__file__).parent]
    files = sorted(p for root in roots for p in root.rglob("*.py"))
    for path in files:
        digest.update(path.relative_to(roots[0].parent).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def brain_key(description: Mapping[str, Any]) -> str:
    """A key for what a brain was built from, and by which code: two replays with equal keys
    build equal brains."""
    keyed = {"code": code_fingerprint(), **description}
    return hashlib.sha256(json.dumps(keyed, sort_keys=True).encode()).hexdigest()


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


def allowed(module: str, name: str) -> bool:
    """Whether a snapshot may name ``module.name``: see the module's docstring."""
    if (module, name) in LIBRARY_NAMES or name in STATE_CLASSES.get(module, ()):
        return True
    if not (module.startswith(DATA_MODULE_PREFIXES) or module in DATA_MODULES) or "." in name:
        return False
    try:
        value = getattr(importlib.import_module(module), name, None)
    except ImportError:
        return False
    return isinstance(value, type) and (dataclasses.is_dataclass(value)
                                        or issubclass(value, enum.Enum))


class _StateUnpickler(pickle.Unpickler):
    def __init__(self, file: io.BytesIO, externals: Mapping[str, Any], origin: str) -> None:
        super().__init__(file)
        self._externals = externals
        self._origin = origin

    def find_class(self, module: str, name: str) -> Any:
        if not allowed(module, name):
            raise SnapshotError(f"{self._origin}: names {module}.{name}, which is no part of a "
                                "replay's state (a forged or foreign file?); not loaded")
        return super().find_class(module, name)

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
    except SnapshotError:
        raise
    except Exception as err:  # a damaged pickle raises many kinds (ValueError, KeyError, ...)
        raise SnapshotError(f"{origin}: the snapshot does not load: "
                            f"{type(err).__name__}: {err}") from None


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
    header = dataclasses.replace(header, payload_sha256=hashlib.sha256(payload).hexdigest())
    with contextlib.suppress(OutputExistsError):  # another replay wrote the same state meanwhile
        write_bytes(path, MAGIC + header.to_json().encode() + b"\n" + payload, overwrite=False)
    return path


def _read_head(stream: io.BufferedReader, path: Path) -> SnapshotHeader:
    if stream.read(len(MAGIC)) != MAGIC:
        raise SnapshotError(f"{path}: not an objnav snapshot")
    line = stream.readline(MAX_HEADER_BYTES)
    if not line.endswith(b"\n"):
        raise SnapshotError(f"{path}: not a snapshot header (no end of line in its first "
                            f"{MAX_HEADER_BYTES} bytes)")
    return SnapshotHeader.from_json(line.decode("utf-8", "replace"), str(path))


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
            payload = stream.read()
    except OSError as err:
        raise SnapshotError(f"{path}: cannot read: {err.strerror}") from None
    if hashlib.sha256(payload).hexdigest() != header.payload_sha256:
        raise SnapshotError(f"{path}: damaged or cut short (its checksum does not match)")
    return header, loads_state(payload, externals, str(path))


def snapshots_in(folder: Path, source_sha256: str, key: str) -> Iterator[tuple[Path, SnapshotHeader]]:
    """The snapshots in ``folder`` of this log and this brain (others are skipped)."""
    if not folder.is_dir():
        raise SnapshotError(f"{folder}: no such snapshot folder")
    for path in sorted(folder.glob(f"*{SUFFIX}")):
        try:
            header = read_header(path)
        except SnapshotError as err:
            # A snapshot is only ever a shortcut: without it the state is rebuilt.
            log.warning("%s; passed over", err)
            continue
        if header.source_sha256 == source_sha256 and header.brain_key == key:
            yield path, header


def latest_before(folder: Path, source_sha256: str, key: str, time_ns: int,
                  externals: Mapping[str, Any] | None = None) -> tuple[Path, SnapshotHeader] | None:
    """The newest snapshot at or before ``time_ns`` that loads (checksum, allowed names, whole
    pickle); each one that does not is passed over with a warning, and with none the replay
    rebuilds its state from the start."""
    usable = sorted(((h.time_ns, str(p), p, h) for p, h in snapshots_in(folder, source_sha256, key)
                     if h.time_ns <= time_ns), reverse=True)
    for _, _, path, header in usable:
        try:
            read_snapshot(path, externals if externals is not None else _AnyExternal())
        except SnapshotError as err:
            log.warning("%s; passed over (the state is rebuilt without it)", err)
            continue
        return path, header
    return None


class _AnyExternal(dict[str, Any]):
    """Stands for every external object when a snapshot is only checked, not used."""

    def __contains__(self, key: object) -> bool:
        return True

    def __missing__(self, key: str) -> None:
        return None


__all__ = ["SnapshotError", "SnapshotHeader", "brain_key", "dumps_state",
           "latest_before", "loads_state", "read_header", "read_snapshot", "snapshots_in",
           "write_snapshot"]
