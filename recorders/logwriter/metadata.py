"""What a log says about itself: the ``objnav.run`` metadata record and the attachments."""

from __future__ import annotations

import platform
from dataclasses import dataclass, field
from enum import StrEnum
from importlib.metadata import PackageNotFoundError, version

from objnav import __version__ as objnav_version

RUN_METADATA = "objnav.run"


class AttachmentKind(StrEnum):
    """The attachments that let a log replay with nothing else at hand."""

    SCENE = "scene"
    CONFIG = "config"
    SEMANTIC_MODEL = "semantic-model"

    @property
    def file_name(self) -> str:
        return _ATTACHMENT_FILES[self][0]

    @property
    def media_type(self) -> str:
        return _ATTACHMENT_FILES[self][1]


_ATTACHMENT_FILES = {
    AttachmentKind.SCENE: ("scene.toml", "application/toml"),
    AttachmentKind.CONFIG: ("config.json", "application/json"),
    AttachmentKind.SEMANTIC_MODEL: ("semantic_model.json", "application/json"),
}


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    data: bytes
    log_time_ns: int = 0
    create_time_ns: int = 0


def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def software_versions() -> dict[str, str]:
    return {
        "objnav": objnav_version,
        "python": platform.python_version(),
        "mcap": _package_version("mcap"),
        "rosbags": _package_version("rosbags"),
    }


@dataclass(frozen=True)
class RunMetadata:
    """The ``objnav.run`` record: what was run, with what, and how to reproduce it."""

    seed: int
    target: str = ""
    strategy: str = ""
    source: str = ""  # sim, synthetic, import, replay ...
    scene: str = ""
    model_hash: str = ""
    extra: dict[str, str] = field(default_factory=dict)

    def to_record(self, versions: dict[str, str] | None = None) -> dict[str, str]:
        record = {
            "seed": str(self.seed),
            "target": self.target,
            "strategy": self.strategy,
            "source": self.source,
            "scene": self.scene,
            "model_hash": self.model_hash,
        }
        for name, value in sorted((versions or software_versions()).items()):
            record[f"version.{name}"] = value
        for key, value in sorted(self.extra.items()):
            record[f"extra.{key}"] = value
        return record

    @classmethod
    def from_record(cls, record: dict[str, str]) -> RunMetadata:
        try:
            seed = int(record.get("seed", "0"))
        except ValueError:
            raise ValueError(f"objnav.run seed {record.get('seed')!r} is not an integer") from None
        return cls(
            seed=seed,
            target=record.get("target", ""),
            strategy=record.get("strategy", ""),
            source=record.get("source", ""),
            scene=record.get("scene", ""),
            model_hash=record.get("model_hash", ""),
            extra={k[len("extra."):]: v for k, v in record.items() if k.startswith("extra.")},
        )

    @staticmethod
    def versions_in(record: dict[str, str]) -> dict[str, str]:
        return {k[len("version."):]: v for k, v in record.items() if k.startswith("version.")}
