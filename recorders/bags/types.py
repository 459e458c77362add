"""Message types: decoding each connection with its own definition, and re-typing messages into
the ROS 2 types objnav writes.

Every connection decodes with the definition its bag carries (ROS 1 bags always carry one, ROS 2
bags from Humble on do), so a type objnav has never heard of decodes. A connection without a
definition falls back to the standard types (ROS 1 Noetic for ROS 1, objnav's ROS 2 Humble store
for ROS 2, both with mask_rcnn_ros); anything else is skipped with that reason.

The log is written with one target typestore: ROS 2 Humble plus objnav's types, plus every
foreign type a kept topic needs (registered from the bag's definition). A decoded message is
re-typed into the target type of the same name field by field — ROS 1 messages differ from
their ROS 2 twins in small ways (``Header.seq``; ``CameraInfo.K`` is ``k``). A field with no
place in the target type makes the topic incompatible, decided once per connection, so nothing
is lost quietly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import Any

import numpy as np
from rosbags.interfaces import MessageDefinitionFormat, Nodetype
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.base import normalize_fieldname
from rosbags.typesys.store import Typestore

from objnav.messages.typestore import new_typestore
from objnav.messages.typestore import typestore as objnav_typestore
from recorders.bags.sources import SourceConnection

IDL_SEPARATOR = "=" * 80 + "\n"
BAG_MESSAGE_PACKAGES = ("mask_rcnn_ros",)

# Fields a ROS 1 type has and its ROS 2 twin dropped, which re-typing may leave behind.
DROPPABLE_FIELDS = frozenset({("std_msgs/msg/Header", "seq")})

_DTYPES: dict[str, np.dtype[Any]] = {
    "bool": np.dtype(np.bool_), "byte": np.dtype(np.uint8), "char": np.dtype(np.uint8),
    "int8": np.dtype(np.int8), "uint8": np.dtype(np.uint8), "int16": np.dtype(np.int16),
    "uint16": np.dtype(np.uint16), "int32": np.dtype(np.int32), "uint32": np.dtype(np.uint32),
    "int64": np.dtype(np.int64), "uint64": np.dtype(np.uint64),
    "float32": np.dtype(np.float32), "float64": np.dtype(np.float64),
}


class DefinitionProblem(Exception):
    """Why a connection cannot be decoded or re-typed (becomes a skip reason in the summary)."""

    def __init__(self, reason: str, note: str) -> None:
        super().__init__(note)
        self.reason = reason
        self.note = note


def bag_message_definitions() -> dict[str, str]:
    """``{"pkg/msg/Name": text}`` of the .msg files shipped with the importer (mask_rcnn_ros)."""
    root = files("recorders.bags") / "msg"
    found: dict[str, str] = {}
    for package in BAG_MESSAGE_PACKAGES:
        for entry in sorted((root / package / "msg").iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".msg"):
                found[f"{package}/msg/{entry.name[:-4]}"] = entry.read_text("utf-8")
    return found


def _with_bag_types(store: Typestore) -> Typestore:
    types: dict[str, Any] = {}
    for name, text in bag_message_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


@cache
def ros1_fallback() -> Typestore:
    return _with_bag_types(get_typestore(Stores.ROS1_NOETIC))


@cache
def ros2_fallback() -> Typestore:
    return _with_bag_types(new_typestore())


def types_from_definition(fmt: MessageDefinitionFormat, text: str, msgtype: str) -> dict[str, Any]:
    if fmt is MessageDefinitionFormat.MSG:
        return dict(get_types_from_msg(text, msgtype))
    types: dict[str, Any] = {}
    if text.startswith(IDL_SEPARATOR + "IDL: "):
        for part in text.split(IDL_SEPARATOR)[1:]:
            _header, idl = part.split("\n", 1)
            types.update(get_types_from_idl(idl))
    else:
        types.update(get_types_from_idl(text))
    return types


@dataclass(frozen=True)
class Decoder:
    store: Typestore
    msgtype: str
    ros1: bool

    def decode(self, data: bytes | memoryview) -> Any:
        if self.ros1:
            return self.store.deserialize_ros1(data, self.msgtype)
        return self.store.deserialize_cdr(data, self.msgtype)


class TypeRegistry:
    """Decoders for the bags' connections and the target typestore the log is written with."""

    NO_DEFINITION = "no definition"
    BAD_DEFINITION = "bad definition"
    INCOMPATIBLE = "incompatible definition"

    def __init__(self) -> None:
        self.target: Typestore = new_typestore()
        self._base_names = frozenset(self.target.fielddefs)
        self._sources: dict[tuple[str, str, str, bool], Typestore] = {}
        self._registered_from: dict[str, SourceConnection] = {}
        self._retypers: dict[tuple[int, str], Retyper] = {}

    # --- decoding -----------------------------------------------------------------------------

    def decoder(self, connection: SourceConnection) -> Decoder:
        ros1 = connection.kind.is_ros1
        msgtype = connection.msgtype
        if not connection.has_definition:
            fallback = ros1_fallback() if ros1 else ros2_fallback()
            if msgtype not in fallback.fielddefs:
                raise DefinitionProblem(self.NO_DEFINITION,
                                        f"the bag has no definition of {msgtype} and it is no "
                                        "standard type")
            return Decoder(fallback, msgtype, ros1)
        key = (connection.definition_format.name, connection.definition, msgtype, ros1)
        store = self._sources.get(key)
        if store is None:
            try:
                types = types_from_definition(connection.definition_format,
                                              connection.definition, msgtype)
                store = get_typestore(Stores.EMPTY)
                store.register(types)
            except Exception as err:  # rosbags' parsers raise several kinds of errors
                raise DefinitionProblem(self.BAD_DEFINITION,
                                        f"its definition of {msgtype} does not parse: "
                                        f"{err}") from None
            if msgtype not in store.fielddefs:
                raise DefinitionProblem(self.BAD_DEFINITION,
                                        f"its definition does not define {msgtype}")
            self._sources[key] = store
        return Decoder(store, msgtype, ros1)

    # --- target types -------------------------------------------------------------------------

    def keep_type(self, connection: SourceConnection, decoder: Decoder) -> Retyper:
        """A re-typer from the connection's type to the target type of the same name, registering
        the foreign types it needs in the target store."""
        msgtype = decoder.msgtype
        missing = self._missing_names(decoder.store, msgtype)
        if missing:
            first = self._registered_from.get(msgtype)
            wanted = {name: decoder.store.fielddefs[name] for name in missing}
            types = {name: (consts, fields) for name, (consts, fields) in wanted.items()}
            try:
                self.target.register(types)  # type: ignore[arg-type]
            except Exception as err:  # TypesysError, or code generation failing
                where = f" (first seen in {first.bag})" if first else ""
                raise DefinitionProblem(self.INCOMPATIBLE,
                                        f"{msgtype} cannot be registered{where}: {err}") from None
            for name in missing:
                self._registered_from.setdefault(name, connection)
        return self.retyper(decoder, msgtype)

    def _missing_names(self, source: Typestore, msgtype: str) -> list[str]:
        """``msgtype`` and the types it uses that the target store lacks, dependencies first."""
        order: list[str] = []
        seen: set[str] = set()

        def visit(name: str) -> None:
            if name in seen:
                return
            seen.add(name)
            for _field, (kind, desc) in source.fielddefs[name][1]:
                sub = _named_type(kind, desc)
                if sub is not None:
                    visit(sub)
            if name not in self.target.fielddefs:
                order.append(name)

        visit(msgtype)
        return order

    def retyper(self, decoder: Decoder, target_type: str) -> Retyper:
        key = (id(decoder.store), target_type)
        retyper = self._retypers.get(key)
        if retyper is None:
            retyper = Retyper(decoder.store, decoder.msgtype, self.target, target_type)
            self._retypers[key] = retyper
        return retyper

    def same_definition(self, decoder: Decoder) -> bool:
        """Whether CDR bytes of the connection are valid bytes of the target type as they are."""
        if decoder.ros1 or decoder.msgtype not in self.target.fielddefs:
            return False
        if decoder.store is ros2_fallback() or decoder.store is objnav_typestore():
            return decoder.msgtype in self._base_names
        try:
            ours = self.target.generate_msgdef(decoder.msgtype, ros_version=2)[0]
            theirs = decoder.store.generate_msgdef(decoder.msgtype, ros_version=2)[0]
        except Exception:  # a definition rosbags cannot render is not the same as ours
            return False
        return ours == theirs


def _named_type(kind: int, desc: Any) -> str | None:
    if kind == Nodetype.NAME:
        return str(desc)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        (sub_kind, sub_desc), _length = desc
        return _named_type(sub_kind, sub_desc)
    return None


# --- re-typing --------------------------------------------------------------------------------

Convert = Callable[[Any], Any]


class Retyper:
    """Builds target-type messages from source-type ones, field by field (planned once)."""

    def __init__(self, source: Typestore, source_type: str, target: Typestore,
                 target_type: str) -> None:
        self.source = source
        self.target = target
        self.source_type = source_type
        self.target_type = target_type
        self._plans: dict[tuple[str, str], Convert] = {}
        self.convert = self._plan(source_type, target_type, source_type)

    def __call__(self, message: Any) -> Any:
        return self.convert(message)

    def _plan(self, source_type: str, target_type: str, path: str) -> Convert:
        key = (source_type, target_type)
        planned = self._plans.get(key)
        if planned is not None:
            return planned
        # A placeholder lets recursive types refer to themselves while they are planned.
        slot: list[Convert] = []
        self._plans[key] = lambda value: slot[0](value)
        source_fields = {name.lower(): (name, kind, desc)
                         for name, (kind, desc) in self.source.fielddefs[source_type][1]}
        target_fields = self.target.fielddefs[target_type][1]
        target_lower = {name.lower() for name, _ in target_fields}
        for lower, (name, _kind, _desc) in source_fields.items():
            if lower not in target_lower and (target_type, lower) not in DROPPABLE_FIELDS:
                raise DefinitionProblem(
                    TypeRegistry.INCOMPATIBLE,
                    f"{path}.{name} has no place in the ROS 2 type {target_type}")
        steps: list[tuple[str, str | None, Convert]] = []
        for name, (kind, desc) in target_fields:
            found = source_fields.get(name.lower())
            if found is None:
                steps.append((normalize_fieldname(name), None,
                              _filler(_default(self.target, kind, desc))))
                continue
            source_name, source_kind, source_desc = found
            steps.append((normalize_fieldname(name), normalize_fieldname(source_name),
                          self._field(source_kind, source_desc, kind, desc, f"{path}.{name}")))
        cls = self.target.types[target_type]

        def convert(value: Any) -> Any:
            return cls(**{name: step(getattr(value, source_name) if source_name else None)
                          for name, source_name, step in steps})

        slot.append(convert)
        self._plans[key] = convert
        return convert

    def _field(self, s_kind: int, s_desc: Any, t_kind: int, t_desc: Any, path: str) -> Convert:
        def incompatible() -> DefinitionProblem:
            return DefinitionProblem(TypeRegistry.INCOMPATIBLE,
                                     f"{path} differs in kind from the ROS 2 type "
                                     f"{self.target_type}")

        if t_kind == Nodetype.BASE:
            if s_kind != Nodetype.BASE:
                raise incompatible()
            return _scalar(str(t_desc[0]))
        if t_kind == Nodetype.NAME:
            if s_kind != Nodetype.NAME:
                raise incompatible()
            return self._plan(str(s_desc), str(t_desc), path)
        if t_kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            if s_kind not in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                raise incompatible()
            (s_sub_kind, s_sub), _ = s_desc
            (t_sub_kind, t_sub), length = t_desc
            fixed = int(length) if t_kind == Nodetype.ARRAY else None
            if t_sub_kind == Nodetype.BASE and str(t_sub[0]) in _DTYPES:
                if s_sub_kind != Nodetype.BASE:
                    raise incompatible()
                dtype = _DTYPES[str(t_sub[0])]
                return lambda value: _checked(np.asarray(value, dtype=dtype), fixed, path)
            element = self._field(s_sub_kind, s_sub, t_sub_kind, t_sub, f"{path}[]")
            return lambda value: _checked([element(v) for v in value], fixed, path)
        raise incompatible()


def _filler(default: Any) -> Convert:
    if callable(default):
        return lambda _value: default()
    return lambda _value: default


def _checked(values: Any, fixed: int | None, path: str) -> Any:
    if fixed is not None and len(values) != fixed:
        raise ValueError(f"{path} holds {len(values)} values, the ROS 2 type {fixed}")
    return values


def _scalar(base: str) -> Convert:
    if base == "bool":
        return bool
    if base in ("float32", "float64"):
        return float
    if base == "string":
        return str
    return int


def _default(store: Typestore, kind: int, desc: Any) -> Any:
    """A value for a target field the source type lacks (a callable where it must be fresh)."""
    if kind == Nodetype.BASE:
        base = str(desc[0])
        return {"bool": False, "string": "", "float32": 0.0, "float64": 0.0}.get(base, 0)
    if kind == Nodetype.NAME:
        name = str(desc)
        cls = store.types[name]
        fields = [(normalize_fieldname(n), _default(store, k, d))
                  for n, (k, d) in store.fielddefs[name][1]]
        return lambda: cls(**{n: v() if callable(v) else v for n, v in fields})
    (sub_kind, sub), length = desc
    if sub_kind == Nodetype.BASE and str(sub[0]) in _DTYPES:
        dtype = _DTYPES[str(sub[0])]
        size = int(length) if kind == Nodetype.ARRAY else 0
        return lambda: np.zeros(size, dtype=dtype)
    element = _default(store, sub_kind, sub)
    if kind == Nodetype.ARRAY:
        return lambda: [element() if callable(element) else element for _ in range(int(length))]
    return list
