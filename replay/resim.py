"""Closed-loop resimulation: re-run a sim log's episode — same scene (from the log), start and
seed — with a changed brain, and compare outcomes."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from recorders.errors import RecorderError
from recorders.logwriter import LogWriter
from recorders.sim.episode import EPISODE_METADATA, EpisodeResult, run_episode
from replay.atomic import check_output
from replay.changes import Changes, sim_config
from replay.errors import ReplayError
from replay.reader import LogReader


@dataclass(frozen=True)
class Outcome:
    outcome: str
    time_s: float
    path_length_m: float
    spl: float

    @classmethod
    def from_record(cls, record: dict[str, str]) -> Outcome:
        def number(key: str) -> float:
            try:
                return float(record.get(key, "nan"))
            except ValueError:  # a damaged record: shown as unknown, not a crash
                return math.nan

        return cls(record.get("outcome", "?"), number("time_s"), number("path_length_m"),
                   number("spl"))

    @classmethod
    def from_result(cls, result: EpisodeResult) -> Outcome:
        return cls(result.outcome.value, result.time_s, result.path_length_m, result.spl)


def resimulate(source: Path, output: Path, changes: Changes, *,
               overwrite: bool = False) -> tuple[Outcome | None, Outcome]:
    """Record the changed episode to ``output`` (never onto ``source`` or the model read)."""
    inputs = [source, changes.model if changes.model and Path(changes.model).is_file() else None]
    check_output(output, overwrite=overwrite, inputs=inputs)
    with LogReader(source) as reader:
        config = sim_config(reader, changes)
        if changes.model is not None:
            config = replace(config, model=changes.model)
        scene = reader.attachment("scene.toml")
        model = None if changes.model is not None else reader.attachment("semantic_model.json")
        record = reader.metadata().get(EPISODE_METADATA)
    if scene is None:
        raise ReplayError(f"{source}: no scene.toml attachment to resimulate in")
    original = Outcome.from_record(record) if record else None
    with tempfile.TemporaryDirectory(prefix="objnav-resim-") as folder:
        scene_file = Path(folder) / "scene.toml"
        scene_file.write_bytes(scene)
        try:
            writer = LogWriter(output, overwrite=overwrite, inputs=inputs)
        except RecorderError as err:
            raise ReplayError(str(err)) from None
        with writer:
            result = run_episode(config, writer, scene_file=scene_file, model_data=model)
            writer.add_metadata("objnav.resim", {"source": str(source),
                                                 "changes": str(changes.describe())})
    return original, Outcome.from_result(result)
