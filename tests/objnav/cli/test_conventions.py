"""The conventions every command keeps: help names each default once, --json is one document,
times print exactly, absent values are nulls, topics may lack their leading slash."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from objnav.cli import format as fmt
from objnav.cli.args import topic_name
from objnav.cli.helpformat import default_text
from objnav.cli.main import build_parser, main
from objnav.messages import convert
from recorders.logwriter import LogWriter
from recorders.sim.episode import EPOCH_NS
from tests.conftest import write_synthetic
from tests.recorders.sim.scenes import ONE_ROOM, write


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in args])
    except SystemExit as exit_:
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *args: object) -> object:
    """The command's stdout, which must be exactly one JSON document."""
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


# --- help -------------------------------------------------------------------------------------

def parsers(parser: argparse.ArgumentParser, name: str = "objnav"
            ) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, child in action.choices.items():
                yield from parsers(child, f"{name} {sub}")


def option_help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    """The option's entry in the parser's --help, joined onto one line."""
    formatter = parser._get_formatter()
    return " ".join(formatter._format_action(action).split())


def test_every_option_has_help_and_names_its_default_once() -> None:
    checked = 0
    for name, parser in parsers(build_parser()):
        for action in parser._actions:
            if not action.option_strings or action.help == argparse.SUPPRESS:
                continue
            flag = f"{name} {action.option_strings[-1]}"
            assert action.help, f"{flag}: no help"
            text = option_help(parser, action)
            default = default_text(action)
            assert text.count("(default") <= 1, f"{flag}: {text}"
            if default is not None:
                checked += 1
                assert text.count("(default") == 1, f"{flag} shows no default: {text}"
                if "(default" not in (action.help or ""):  # the formatter's own words
                    # Compared without spaces: the help wraps long defaults at hyphens.
                    expected = "".join(f"(default: {default})".split())
                    assert expected in "".join(text.split()), f"{flag}: {text}"
    assert checked > 100  # every subcommand was walked


def test_defaults_are_written_by_the_formatter(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = run(capsys, "bench", "nav", "--help")
    text = " ".join(out.split())
    assert "(default: 10)" in text and "(default: runs/bench-nav)" in text
    assert "(default: 300)" in text and "the number of CPUs" in text
    assert "issue" not in text and "semantic-frontier beats semantic on SPL" in text
    _, out, _ = run(capsys, "record", "sim", "--help")
    text = " ".join(out.split())
    assert "(default: random)" in text and "(default: 0)" in text  # an enum, by its value
    assert "(default: pi/3, the paper's Kinect)" in text and "1.047" not in text
    assert "(default: LOG.png)" in text


# --- --json -----------------------------------------------------------------------------------

def test_record_export_import_print_one_json_document(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    log = tmp_path / "synthetic.mcap"
    recorded = run_json(capsys, "record", "synthetic", "-o", log, "--duration", "1", "--width",
                        "32", "--height", "24")
    assert isinstance(recorded, dict)
    assert recorded["log"] == str(log) and recorded["messages"] > 10
    assert recorded["config"]["duration_s"] == 1.0

    bag = tmp_path / "bag"
    exported = run_json(capsys, "export", "rosbag2", log, bag)
    assert isinstance(exported, dict)
    assert exported["messages"] == recorded["messages"]
    assert {t["topic"] for t in exported["topics"]} >= {"/odom", "/camera/color/image_raw"}
    assert exported["end_ns"] > exported["start_ns"]

    imported = run_json(capsys, "import", bag, "-o", tmp_path / "back.mcap")
    assert isinstance(imported, dict)
    assert imported["written"] is True and imported["messages_written"] > 0
    assert any(row["source"] == "/odom" for row in imported["rows"])

    listed = run_json(capsys, "import", "--list-profiles")
    assert isinstance(listed, dict)
    assert "turtlebot3-kinect" in {p["name"] for p in listed["profiles"]}

    package = run_json(capsys, "export", "ros-package", tmp_path / "objnav_msgs")
    assert isinstance(package, dict)
    assert "Decision" in package["messages"] and "vision_msgs" in package["dependencies"]


def test_record_sim_eval_map_and_bench_nav_print_one_json_document(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    log = tmp_path / "episode.mcap"
    episode = run_json(capsys, "record", "sim", "--scene", scene, "--max-time", "3", "--width",
                       "96", "--height", "72", "-o", log)
    assert isinstance(episode, dict)
    assert episode["log"] == str(log) and episode["outcome"] in ("success", "timeout")
    assert episode["strategy"] == "random" and episode["png"] == str(log.with_suffix(".png"))
    grid = run_json(capsys, "eval", "map", log)
    assert isinstance(grid, list) and len(grid) == 1

    bench = run_json(capsys, "bench", "nav", "--strategies", "oracle", "--targets", "cup",
                     "--trials", "1", "--scenes", scene, "--max-time", "25", "--workers", "1",
                     "--out-dir", tmp_path / "runs")
    assert isinstance(bench, dict)
    [row] = bench["rows"]
    assert row["strategy"] == "oracle" and row["target"] == "cup"
    assert row["cause"] is None if row["success"] else isinstance(row["cause"], str)
    assert bench["verdicts"] == [] or all(isinstance(v, str) for v in bench["verdicts"])


# --- times ------------------------------------------------------------------------------------

def test_times_print_from_the_integer_nanoseconds() -> None:
    assert fmt.duration(39_400_000_000) == "39.400 s"
    assert fmt.stamp(1_700_000_039_400_000_000) == (
        "2023-11-14 22:13:59.400 UTC (1700000039.400000000)")


def test_info_prints_an_end_time_of_39_4_s_exactly(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    log = tmp_path / "times.mcap"
    with LogWriter(log) as writer:
        for t_ns in (EPOCH_NS, EPOCH_NS + 39_400_000_000):
            writer.write("/cmd_vel", convert.twist_to_msg(convert.Velocity(0.1, 0.0)), t_ns)
    code, out, _ = run(capsys, "info", log)
    assert code == 0
    assert "(1700000039.400000000)" in out and "39.400 s" in out
    assert "400000095" not in out


# --- nulls in tables --------------------------------------------------------------------------

def test_absent_values_are_nulls_in_written_parquet(tmp_path: Path) -> None:
    import polars as pl

    from bench.navigation import Trial, TrialResult, write_parquet
    from replay.batch import BatchRow, write_table

    rows = [BatchRow("a.mcap", "error", 0, 0, 0, 0, 0, None, None, 0.0, "a.mcap: damaged"),
            BatchRow("b.mcap", "identical", 10, 5, 0, 0, 0, None, None, 1.5, None)]
    write_table(rows, tmp_path / "batch.parquet")
    batch = pl.read_parquet(tmp_path / "batch.parquet").to_dicts()
    assert [r["error"] for r in batch] == ["a.mcap: damaged", None]
    assert [r["first_divergence_topic"] for r in batch] == [None, None]

    trial = Trial("oracle", "cup", 0, "x.mcap", 300.0)
    results = [TrialResult(trial, True, 12.0, 3.0, 0.9, 0.9, shortest_m=2.7),
               TrialResult(trial, False, 300.0, 9.0, 0.0, 0.1, cause="never saw the target")]
    write_parquet(results, tmp_path / "nav.parquet")
    nav = pl.read_parquet(tmp_path / "nav.parquet").to_dicts()
    assert [r["cause"] for r in nav] == [None, "never saw the target"]
    assert nav[0]["distance_to_goal_m"] is None  # not measured: infinite, not a number
    assert not any(value == "" for r in nav + batch for value in r.values())
    assert math.isclose(nav[0]["shortest_m"], 2.7)

    from objnav.semantic.corpus import Corpus, Sentence

    corpus = Corpus([Sentence(("cup", "table"), "coco", "1"),
                     Sentence(("bed", "lamp"), "run.mcap", "2", "bedroom", 5)])
    corpus.write_parquet(tmp_path / "corpus.parquet")
    stored = pl.read_parquet(tmp_path / "corpus.parquet").to_dicts()
    assert [(r["place_type"], r["log_time_ns"]) for r in stored] == [(None, None), ("bedroom", 5)]
    assert Corpus.read_parquet(tmp_path / "corpus.parquet").sentences == corpus.sentences


# --- topics -----------------------------------------------------------------------------------

def test_a_topic_name_takes_its_leading_slash() -> None:
    assert topic_name("groundtruth") == "/groundtruth"
    assert topic_name("/odom") == "/odom"
    assert topic_name("tf:map:base_link") == "/tf:map:base_link"
    for bad in ("", "/", "  "):
        with pytest.raises(argparse.ArgumentTypeError, match="not a topic name"):
            topic_name(bad)


def test_topics_without_the_slash_are_accepted(capsys: pytest.CaptureFixture[str],
                                               tmp_path: Path) -> None:
    log = tmp_path / "run.mcap"
    write_synthetic(log)
    code, out, err = run(capsys, "log", "cat", log, "--topics", "odom", "--limit", "2")
    assert code == 0 and "warning" not in err
    assert [json.loads(line)["topic"] for line in out.splitlines()] == ["/odom", "/odom"]
    evaluation = run_json(capsys, "eval", "trajectory", "--log", log, "--gt-topic",
                          "ground_truth/pose", "--est-topic", "odom")
    assert isinstance(evaluation, dict) and evaluation
    with_slash = run_json(capsys, "eval", "trajectory", "--log", log, "--gt-topic",
                          "/ground_truth/pose", "--est-topic", "/odom")
    assert evaluation == with_slash
