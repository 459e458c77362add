"""Every command by the one output rule, every number checked, and the messages of issue 15:
one-line errors, nothing overwritten without --force, never an input, nothing left on failure."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from objnav.cli.main import main
from objnav.paths import datasets_dir
from recorders.logwriter import Attachment, LogWriter
from replay.reader import LogReader


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in args])
    except SystemExit as exit_:  # argparse usage errors
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str, *fragments: str) -> str:
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s random-search episode at 64x48 (and its picture beside it)."""
    path = tmp_path_factory.mktemp("sim") / "sim.mcap"
    assert main(["record", "sim", "-o", str(path), "--max-time", "3", "--width", "64",
                 "--height", "48", "--seed", "1"]) == 0
    return path


@pytest.fixture
def log_copy(sim_log: Path, tmp_path: Path) -> Path:
    path = tmp_path / "c.mcap"
    shutil.copyfile(sim_log, path)
    return path


def _same_bytes(path: Path, original: Path) -> bool:
    return path.read_bytes() == original.read_bytes()


# --- inputs are never written over, even with --force ---------------------------------------

def test_replay_onto_its_own_log_is_refused(capsys: pytest.CaptureFixture[str], log_copy: Path,
                                            sim_log: Path, tmp_path: Path) -> None:
    link, hard = tmp_path / "link.mcap", tmp_path / "hard.mcap"
    link.symlink_to(log_copy)
    os.link(log_copy, hard)
    for output in (log_copy, link, hard):
        code, _, err = run(capsys, "replay", log_copy, "-o", output, "--force")
        one_line_error(code, err, str(output), "is one of the inputs")
    assert _same_bytes(log_copy, sim_log)
    code, _, err = run(capsys, "replay", log_copy, "--verify", "--table", log_copy, "--force")
    one_line_error(code, err, "is one of the inputs")


def test_derived_outputs_onto_their_input_are_refused(
        capsys: pytest.CaptureFixture[str], log_copy: Path, sim_log: Path, tmp_path: Path) -> None:
    gt = tmp_path / "gt.txt"
    shutil.copyfile(datasets_dir() / "tum-fr1_xyz" / "groundtruth.txt", gt)
    est = datasets_dir() / "tum-fr1_xyz" / "rgbdslam.txt"
    before = gt.read_bytes()
    cases = [
        ["resim", log_copy, "-o", log_copy, "--force"],
        ["map", "export", log_copy, "-o", log_copy, "--force"],
        ["map", "export", log_copy, "-o", tmp_path / "m.bt", "--png", log_copy, "--force"],
        ["eval", "trajectory", "--gt", gt, "--est", est, "--png", gt, "--force"],
        ["corpus", "build", log_copy, "-o", log_copy, "--force"],
        ["model", "rebuild", log_copy, "-o", log_copy, "--force"],
        ["detect", log_copy, "-o", log_copy, "--weights", tmp_path / "w.pt", "--force"],
        ["log", "view", log_copy, "-o", log_copy, "--force"],
    ]
    for case in cases:
        code, _, err = run(capsys, *case)
        one_line_error(code, err, "is one of the inputs")
    assert _same_bytes(log_copy, sim_log) and gt.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap", "gt.txt"]


def test_two_outputs_on_one_path_are_refused(capsys: pytest.CaptureFixture[str], log_copy: Path,
                                             tmp_path: Path) -> None:
    x = tmp_path / "x"
    for case in (["record", "sim", "-o", x, "--png", x, "--force"],
                 ["map", "export", log_copy, "-o", x, "--png", x, "--force"],
                 ["scene", "render", "apartment", "--at", "1", "1", "0", "-o", x, "--depth", x]):
        code, _, err = run(capsys, *case)
        one_line_error(code, err, "named for two outputs")
    assert not x.exists()


# --- existing outputs need --force, and are checked before any work --------------------------

def test_record_sim_refuses_an_existing_picture_and_leaves_nothing(
        capsys: pytest.CaptureFixture[str], log_copy: Path, sim_log: Path, tmp_path: Path) -> None:
    new = tmp_path / "new.mcap"
    picture = tmp_path / "new.png"
    picture.write_bytes(b"my picture")
    code, _, err = run(capsys, "record", "sim", "-o", new, "--max-time", "1")
    one_line_error(code, err, f"{picture}: exists (use --force")
    code, _, err = run(capsys, "record", "sim", "-o", new, "--png", log_copy, "--max-time", "1")
    one_line_error(code, err, f"{log_copy}: exists (use --force")
    assert not new.exists() and picture.read_bytes() == b"my picture"
    assert _same_bytes(log_copy, sim_log)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap", "new.png"]


def test_pictures_tables_and_models_need_force(capsys: pytest.CaptureFixture[str],
                                               tmp_path: Path) -> None:
    png = tmp_path / "mine.png"
    png.write_bytes(b"mine")
    model = tmp_path / "model.json"
    model.write_bytes(b"{}")
    coco = tmp_path / "coco.json"
    coco.write_text('{"images": [], "annotations": [], "categories": []}')
    for case in (["model", "show", "paper-office", "--png", png],
                 ["model", "eval", "paper-office", "--coco", coco, "--png", png],
                 ["scene", "render", "apartment", "--at", "1", "1", "0", "-o", png]):
        code, _, err = run(capsys, *case)
        one_line_error(code, err, f"{png}: exists (use --force")
    started = time.perf_counter()
    code, _, err = run(capsys, "model", "default", "-o", model)
    one_line_error(code, err, f"{model}: exists")
    assert time.perf_counter() - started < 5  # at once, not after the minutes of training
    assert png.read_bytes() == b"mine" and model.read_bytes() == b"{}"
    code, _, _ = run(capsys, "model", "show", "paper-office", "--png", png, "--force")
    assert code == 0 and png.read_bytes().startswith(b"\x89PNG")


def test_scene_render_checks_every_output_before_writing(capsys: pytest.CaptureFixture[str],
                                                         tmp_path: Path) -> None:
    new, depth = tmp_path / "new.png", tmp_path / "depth.png"
    depth.write_bytes(b"mine")
    code, _, err = run(capsys, "scene", "render", "apartment", "--at", "1", "1", "0", "-o", new,
                       "--depth", depth, "--width", "32", "--height", "24")
    one_line_error(code, err, f"{depth}: exists")
    assert not new.exists() and depth.read_bytes() == b"mine"


def test_bench_nav_refuses_logs_already_in_out_dir(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    old = tmp_path / "random-cup-0.mcap"
    old.write_bytes(b"last week's run")
    code, _, err = run(capsys, "bench", "nav", "--strategies", "random", "--targets", "cup",
                       "--trials", "1", "--max-time", "1", "--workers", "1", "--out-dir", tmp_path)
    one_line_error(code, err, f"{old}: exists (use --force", "--resume")
    assert old.read_bytes() == b"last week's run"


# --- numbers ----------------------------------------------------------------------------------

NUMBERS = [
    (["record", "sim", "--max-time", "inf"], "--max-time: 'inf' is not finite"),
    (["record", "sim", "--seed", "-1"], "--seed: -1 is out of range (must be in 0..4294967295)"),
    (["record", "sim", "--width", "100000"], "--width: 100000 is out of range (must be in 16..640)"),
    (["record", "sim", "--camera-rate", "nan"], "--camera-rate: 'nan' is not finite"),
    (["record", "synthetic", "--duration", "inf"], "--duration: 'inf' is not finite"),
    (["record", "synthetic", "--chunk-size", "inf"], "--chunk-size: inf is out of range"),
    (["record", "synthetic", "--flush-interval", "1e9"], "--flush-interval: 1e9 is out of range"),
    (["record", "synthetic", "--hfov", "7"], "--hfov: 7 is out of range (must be in (0, 3.14159))"),
]


@pytest.mark.parametrize(("args", "message"), NUMBERS)
def test_record_numbers_are_checked_and_leave_no_stub(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, args: list[str], message: str) -> None:
    code, _, err = run(capsys, *args, "-o", tmp_path / "r.mcap")
    one_line_error(code, err, message)
    assert list(tmp_path.iterdir()) == []


def test_times_poses_and_counts_are_checked(capsys: pytest.CaptureFixture[str],
                                            log_copy: Path, tmp_path: Path) -> None:
    for case, message in (
            (["log", "cat", log_copy, "--start", "nan"], "--start: 'nan' is not finite"),
            (["log", "cat", log_copy, "--start", "inf"], "--start: 'inf' is not finite"),
            (["log", "cat", log_copy, "--end", "nan"], "--end: 'nan' is not finite"),
            (["replay", log_copy, "--start", "inf"], "--start: 'inf' is not finite"),
            (["replay", log_copy, "--workers", "0"], "--workers: 0 is out of range"),
            (["replay", log_copy, "--set", "max_time_s=nan"], "--set max_time_s=nan: not a finite"),
            (["resim", log_copy, "-o", tmp_path / "r.mcap", "--set", "max_time_s=inf"],
             "--set max_time_s=inf: not a finite"),
            (["scene", "render", "apartment", "--at", "1", "1", "inf", "-o", tmp_path / "a.png"],
             "--at: 'inf' is not finite"),
            (["eval", "trajectory", "--gt", "a", "--est", "b", "--max-diff", "inf"],
             "--max-diff: 'inf' is not finite"),
            (["diff", log_copy, log_copy, "--limit", "-3"], "--limit: -3 is out of range")):
        code, _, err = run(capsys, *case)
        one_line_error(code, err, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap"]


def test_unknown_targets_are_refused(capsys: pytest.CaptureFixture[str], log_copy: Path,
                                     tmp_path: Path) -> None:
    for case in (["replay", log_copy, "--target", "unicorn"],
                 ["record", "sim", "-o", tmp_path / "u.mcap", "--target", "unicorn"],
                 ["record", "synthetic", "-o", tmp_path / "u.mcap", "--target", "unicorn"],
                 ["bench", "nav", "--targets", "cup,unicorn", "--out-dir", tmp_path]):
        code, _, err = run(capsys, *case)
        one_line_error(code, err, "'unicorn' is not a COCO class")
    code, _, err = run(capsys, "replay", log_copy, "--target", "tedy bear")
    one_line_error(code, err, "did you mean 'teddy bear'?")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap"]


def test_workers_never_outnumber_the_logs(capsys: pytest.CaptureFixture[str], log_copy: Path,
                                          sim_log: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import replay.batch

    asked: list[int] = []
    real = replay.batch.verify_many

    def spy(logs: list[str], workers: int, **kwargs: object) -> object:
        asked.append(workers)
        return real(logs, workers, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(replay.batch, "verify_many", spy)
    code, out, _ = run(capsys, "replay", "--verify", log_copy, sim_log, "--workers", "32")
    assert code == 0 and "2 of 2 logs replay identically" in out
    assert asked == [2]


# --- messages ---------------------------------------------------------------------------------

def test_replay_names_what_a_log_lacks(capsys: pytest.CaptureFixture[str], sim_log: Path,
                                       synthetic_log: Path, tmp_path: Path) -> None:
    code, _, err = run(capsys, "replay", synthetic_log, "--verify")
    one_line_error(code, err, f"{synthetic_log}: a synthetic recording")
    bare = tmp_path / "bare.mcap"
    with LogReader(sim_log) as reader, LogWriter(bare) as writer:
        for attachment in reader.attachments():
            if attachment.name != "config.json":
                writer.attach(Attachment(attachment.name, attachment.media_type,
                                         bytes(attachment.data)))
        for name, record in reader.metadata().items():
            writer.add_metadata(name, record)
        for m in reader.raw_messages():
            writer.write_serialized(m.topic, m.msgtype, m.data, m.log_time_ns)
    for case in (["replay", bare, "--verify"], ["replay", bare]):
        code, _, err = run(capsys, *case)
        line = one_line_error(code, err, f"{bare}: a sim log without its config.json")
        assert "imported" not in line


def test_a_closed_stdout_ends_quietly(synthetic_log: Path) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    process = subprocess.Popen([sys.executable, "-m", "objnav.cli.main", "info",
                                str(synthetic_log)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, env=env)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()  # as `| head` does once it has its lines
    err = process.stderr.read().decode()
    assert process.wait(timeout=60) == 0, err
    assert err == ""


def test_import_of_a_symlink_loop_is_one_line(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    loop = tmp_path / "loop.bag"
    loop.symlink_to(loop)
    code, _, err = run(capsys, "import", loop, "-o", tmp_path / "out.mcap")
    one_line_error(code, err, f"{loop}: is a loop of symbolic links")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loop.bag"]
