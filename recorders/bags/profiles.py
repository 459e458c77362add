"""Topic-mapping profiles: which topics of a robot's bag become which topics of an objnav log.

A profile is a TOML file (shipped ones in ``datasets/profiles/``, user-written ones given with
``--map``)::

    name = "realsense"
    description = "Intel RealSense D4xx under realsense2_camera"
    keep = ["/tf", "/scan"]               # kept under their own name, as they are
    keep_unmapped = false                 # true: every topic not listed is kept as well
    tf_topics = ["/tf"]                   # where TF comes from (these are the defaults)
    tf_static_topics = ["/tf_static"]

    [[topics]]                            # one per mapped topic
    source = "/camera/color/image_raw"    # with or without the leading slash
    target = "/camera/color/image_raw"    # a topic of the objnav log contract

    [[tf_poses]]                          # a pose topic composed from the TF tree
    target = "/ground_truth/pose"
    parent = "world"
    child = "kinect"

Several ``[[topics]]`` may name one target: the first whose source is in the bag feeds it (so a
profile can list a raw image topic and its compressed twin). Validation names the file and the
key of every mistake.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from objnav.messages.topics import Topic, spec_for
from objnav.paths import datasets_dir
from recorders.bags.errors import ProfileError
from recorders.bags.names import frame_key, topic_key

PROFILES_FOLDER = "profiles"

# The contract topics an import can fill, in the order tables list them.
IMPORT_TARGETS: tuple[Topic, ...] = (
    Topic.COLOR_IMAGE,
    Topic.DEPTH_IMAGE,
    Topic.CAMERA_INFO,
    Topic.ODOM,
    Topic.GROUND_TRUTH_POSE,
    Topic.SLAM_POSE,
    Topic.DETECTIONS,
    Topic.MAP,
    Topic.PLAN,
    Topic.CMD_VEL,
)
# Targets a pose composed from TF can feed.
POSE_TARGETS: tuple[Topic, ...] = (Topic.ODOM, Topic.GROUND_TRUTH_POSE, Topic.SLAM_POSE)

DEFAULT_TF_TOPICS = ("/tf",)
DEFAULT_TF_STATIC_TOPICS = ("/tf_static",)


@dataclass(frozen=True)
class TopicMap:
    source: str  # in topic_key form
    target: Topic


@dataclass(frozen=True)
class TfPose:
    target: Topic
    parent: str  # in frame_key form
    child: str

    @property
    def label(self) -> str:
        return f"tf {self.parent} -> {self.child}"


@dataclass(frozen=True)
class Profile:
    name: str
    description: str = ""
    topics: tuple[TopicMap, ...] = ()
    tf_poses: tuple[TfPose, ...] = ()
    tf_topics: tuple[str, ...] = DEFAULT_TF_TOPICS
    tf_static_topics: tuple[str, ...] = DEFAULT_TF_STATIC_TOPICS
    keep: tuple[str, ...] = ()
    keep_unmapped: bool = False
    path: Path | None = field(default=None, compare=False)  # where it was read from

    @property
    def needed_topics(self) -> tuple[str, ...]:
        """Every source topic the profile reads: mapped ones, and TF when it composes poses."""
        needed = [m.source for m in self.topics]
        if self.tf_poses:
            needed += [*self.tf_topics, *self.tf_static_topics]
        return tuple(dict.fromkeys(needed))


# --- reading ----------------------------------------------------------------------------------

_TOP_KEYS = ("name", "description", "keep", "keep_unmapped", "tf_topics", "tf_static_topics",
             "topics", "tf_poses")
_TOPIC_KEYS = ("source", "target")
_TF_POSE_KEYS = ("target", "parent", "child")


class _Checker:
    """Typed access to a parsed TOML table, with errors that name the file and the key."""

    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, key: str, problem: str) -> ProfileError:
        return ProfileError(f"{self.where}: {key}: {problem}")

    def only(self, table: dict[str, Any], known: tuple[str, ...], prefix: str) -> None:
        for key in table:
            if key not in known:
                raise self.fail(f"{prefix}{key}", f"unknown key (known: {', '.join(known)})")

    def string(self, table: dict[str, Any], key: str, prefix: str, *, required: bool,
               default: str = "") -> str:
        if key not in table:
            if required:
                raise self.fail(f"{prefix}{key}", "missing")
            return default
        value = table[key]
        if not isinstance(value, str) or (required and not value.strip()):
            raise self.fail(f"{prefix}{key}", f"expected a non-empty string, got {value!r}")
        return value.strip()

    def boolean(self, table: dict[str, Any], key: str, default: bool) -> bool:
        value = table.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {value!r}")
        return value

    def strings(self, table: dict[str, Any], key: str, default: tuple[str, ...]) -> tuple[str, ...]:
        value = table.get(key, list(default))
        if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
            raise self.fail(key, f"expected a list of topic names, got {value!r}")
        return tuple(dict.fromkeys(topic_key(v) for v in value))

    def tables(self, table: dict[str, Any], key: str) -> list[dict[str, Any]]:
        value = table.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.fail(key, f"expected [[{key}]] tables")
        return value

    def target(self, value: str, key: str, allowed: tuple[Topic, ...]) -> Topic:
        spec = spec_for(topic_key(value))
        if spec is None or spec.topic not in allowed:
            raise self.fail(key, f"{value!r} is not an import target (known: "
                                 f"{', '.join(t.value for t in allowed)})")
        return spec.topic


def parse_profile(text: str, where: str, path: Path | None = None) -> Profile:
    """The profile in TOML ``text``; ``where`` names it in errors."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ProfileError(f"{where}: does not parse as TOML: {err}") from None
    check = _Checker(where)
    check.only(data, _TOP_KEYS, "")
    name = check.string(data, "name", "", required=True)
    topics: list[TopicMap] = []
    for index, table in enumerate(check.tables(data, "topics")):
        prefix = f"topics[{index}]."
        check.only(table, _TOPIC_KEYS, prefix)
        source = topic_key(check.string(table, "source", prefix, required=True))
        target = check.target(check.string(table, "target", prefix, required=True),
                              f"{prefix}target", IMPORT_TARGETS)
        if any(m.source == source for m in topics):
            raise check.fail(f"{prefix}source", f"{source} is mapped twice")
        topics.append(TopicMap(source, target))
    tf_poses: list[TfPose] = []
    for index, table in enumerate(check.tables(data, "tf_poses")):
        prefix = f"tf_poses[{index}]."
        check.only(table, _TF_POSE_KEYS, prefix)
        target = check.target(check.string(table, "target", prefix, required=True),
                              f"{prefix}target", POSE_TARGETS)
        parent = frame_key(check.string(table, "parent", prefix, required=True))
        child = frame_key(check.string(table, "child", prefix, required=True))
        if parent == child:
            raise check.fail(f"{prefix}child", f"the same frame as parent ({parent!r})")
        tf_poses.append(TfPose(target, parent, child))
    sources = {m.source for m in topics}
    tf_topics = check.strings(data, "tf_topics", DEFAULT_TF_TOPICS)
    tf_static = check.strings(data, "tf_static_topics", DEFAULT_TF_STATIC_TOPICS)
    if tf_poses:
        for key, names in (("tf_topics", tf_topics), ("tf_static_topics", tf_static)):
            clash = sorted(sources & set(names))
            if clash:
                raise check.fail(key, f"{clash[0]} is also a [[topics]] source")
    keep = check.strings(data, "keep", ())
    clash = sorted(sources & set(keep))
    if clash:
        raise check.fail("keep", f"{clash[0]} is also a [[topics]] source")
    if not topics and not tf_poses and not keep:
        raise check.fail("topics", "the profile maps nothing (no [[topics]], [[tf_poses]] or keep)")
    return Profile(
        name=name,
        description=check.string(data, "description", "", required=False),
        topics=tuple(topics),
        tf_poses=tuple(tf_poses),
        tf_topics=tf_topics,
        tf_static_topics=tf_static,
        keep=keep,
        keep_unmapped=check.boolean(data, "keep_unmapped", False),
        path=path,
    )


def load_profile_file(path: Path) -> Profile:
    """The profile in the TOML file ``path`` (``--map FILE``)."""
    try:
        text = path.read_text("utf-8")
    except FileNotFoundError:
        raise ProfileError(f"{path}: no such profile file") from None
    except IsADirectoryError:
        raise ProfileError(f"{path}: is a directory, not a profile file") from None
    except UnicodeDecodeError:
        raise ProfileError(f"{path}: not a text file") from None
    except OSError as err:
        raise ProfileError(f"{path}: cannot read: {err.strerror}") from None
    return parse_profile(text, str(path), path)


def profiles_dir() -> Path:
    return datasets_dir() / PROFILES_FOLDER


def shipped_profile_names() -> tuple[str, ...]:
    """Names of the profiles in ``datasets/profiles`` (their file names without ``.toml``)."""
    folder = profiles_dir()
    return tuple(sorted(p.stem for p in folder.glob("*.toml"))) if folder.is_dir() else ()


def load_profile(name: str) -> Profile:
    """The shipped profile ``name`` (``--profile NAME``)."""
    names = shipped_profile_names()
    if name not in names:
        raise ProfileError(f"unknown profile {name!r} (shipped: {', '.join(names) or 'none'}; "
                           "use --map FILE for your own)")
    profile = load_profile_file(profiles_dir() / f"{name}.toml")
    if profile.name != name:
        raise ProfileError(f"{profile.path}: name: {profile.name!r} differs from the file name")
    return profile


def shipped_profiles() -> tuple[Profile, ...]:
    return tuple(load_profile(name) for name in shipped_profile_names())


# --- writing ----------------------------------------------------------------------------------

def _toml_string(value: str) -> str:
    escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def _toml_list(values: tuple[str, ...]) -> str:
    return "[" + ", ".join(_toml_string(v) for v in values) + "]"


def dump_profile(profile: Profile) -> str:
    """TOML text that ``parse_profile`` reads back to an equal profile."""
    lines = [f"name = {_toml_string(profile.name)}"]
    if profile.description:
        lines.append(f"description = {_toml_string(profile.description)}")
    lines.append(f"keep_unmapped = {'true' if profile.keep_unmapped else 'false'}")
    lines.append(f"tf_topics = {_toml_list(profile.tf_topics)}")
    lines.append(f"tf_static_topics = {_toml_list(profile.tf_static_topics)}")
    lines.append(f"keep = {_toml_list(profile.keep)}")

    def table(header: str, pairs: list[tuple[str, str]]) -> list[str]:
        return ["", f"[[{header}]]", *(f"{k} = {_toml_string(v)}" for k, v in pairs)]

    for mapping in profile.topics:
        lines += table("topics", [("source", mapping.source), ("target", mapping.target.value)])
    for pose in profile.tf_poses:
        lines += table("tf_poses", [("target", pose.target.value), ("parent", pose.parent),
                                    ("child", pose.child)])
    return "\n".join(lines) + "\n"


def describe_profile(profile: Profile) -> list[str]:
    """What the profile maps, one line per mapping (for ``--list-profiles`` and the docs)."""
    lines = [f"{profile.name}: {profile.description}" if profile.description else profile.name]
    for mapping in profile.topics:
        lines.append(f"  {mapping.source} -> {mapping.target.value}")
    for pose in profile.tf_poses:
        lines.append(f"  {' '.join((*profile.tf_topics, *profile.tf_static_topics))} "
                     f"({pose.parent} -> {pose.child}) -> {pose.target.value}")
    if profile.keep:
        lines.append(f"  kept as they are: {', '.join(profile.keep)}")
    lines.append("  other topics: " + ("kept as they are" if profile.keep_unmapped else "skipped"))
    return lines
