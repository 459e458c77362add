"""The `objnav` command: output of each tool, and one-line errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from objnav.cli.main import main
from tests.replay.foreign import write_json_mcap, write_with_mcap_ros2


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in args])
    except SystemExit as exit_:  # argparse: --help, --version, usage errors
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, err: str, *fragments: str) -> None:
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_version_and_help_everywhere(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.startswith("objnav ")
    for command in (["info"], ["log"], ["log", "doctor"], ["log", "recover"], ["log", "cat"],
                    ["record"], ["record", "synthetic"], ["bench"], ["bench", "log"], ["demo"]):
        code, out, _ = run(capsys, *command, "--help")
        assert code == 0 and "usage: objnav" in out, command


def test_info(capsys: pytest.CaptureFixture[str], synthetic_log: Path) -> None:
    code, out, _ = run(capsys, "info", synthetic_log)
    assert code == 0
    assert "Profile:      ros2" in out
    assert "/camera/color/image_raw" in out and "sensor_msgs/msg/Image" in out
    assert "Duration:     1.967 s" in out
    assert "config.json" in out and "objnav.run:" in out
    code, out, _ = run(capsys, "info", synthetic_log, "--json")
    info = json.loads(out)
    topics = {t["topic"]: t for t in info["topics"]}
    assert topics["/odom"]["count"] == 60 and topics["/odom"]["type"] == "nav_msgs/msg/Odometry"
    assert info["metadata"]["objnav.run"]["seed"] == "7"
    assert info["chunks"]["compression"] == {"zstd": info["chunks"]["count"]}


def test_info_on_a_truncated_log_warns(capsys: pytest.CaptureFixture[str],
                                       truncated_log: Path) -> None:
    code, out, err = run(capsys, "info", truncated_log)
    assert code == 0
    assert "truncated" in out
    assert err.startswith("objnav: warning:") and "truncated at byte" in err


def test_doctor_exit_codes(capsys: pytest.CaptureFixture[str], synthetic_log: Path,
                           truncated_log: Path) -> None:
    code, out, _ = run(capsys, "log", "doctor", synthetic_log)
    assert code == 0 and "healthy" in out.splitlines()[-1]
    code, out, _ = run(capsys, "log", "doctor", truncated_log)
    assert code == 1
    assert "FAIL complete file: truncated at byte" in out
    code, out, _ = run(capsys, "log", "doctor", truncated_log, "--json")
    assert code == 1 and json.loads(out)["healthy"] is False


def test_recover(capsys: pytest.CaptureFixture[str], tmp_path: Path, truncated_log: Path) -> None:
    out_path = tmp_path / "saved.mcap"
    code, out, _ = run(capsys, "log", "recover", truncated_log, "-o", out_path)
    assert code == 0 and "saved" in out and "messages" in out
    code, _, _ = run(capsys, "log", "doctor", out_path)
    assert code == 0
    code, _, err = run(capsys, "log", "recover", truncated_log, "-o", out_path)
    assert_one_line_error(code, err, str(out_path), "exists", "--force")
    code, _, _ = run(capsys, "log", "recover", truncated_log, "-o", out_path, "--force")
    assert code == 0


def test_cat(capsys: pytest.CaptureFixture[str], synthetic_log: Path) -> None:
    code, out, _ = run(capsys, "log", "cat", synthetic_log, "--topics", "/camera/color/image_raw",
                       "/odom", "--start", "0.5", "--end", "1.0")
    assert code == 0
    lines = [json.loads(line) for line in out.splitlines()]
    assert {line["topic"] for line in lines} == {"/camera/color/image_raw", "/odom"}
    start = lines[0]["log_time_ns"]
    assert all(start <= line["log_time_ns"] < start + 500_000_000 for line in lines)
    image = next(line for line in lines if line["topic"] == "/camera/color/image_raw")
    assert image["message"]["data"] == {"shape": [64 * 48 * 3], "dtype": "uint8"}
    assert image["message"]["encoding"] == "rgb8"
    odom = next(line for line in lines if line["topic"] == "/odom")
    assert odom["message"]["pose"]["covariance"] == {"shape": [36], "dtype": "float64"}
    code, out, _ = run(capsys, "log", "cat", synthetic_log, "--limit", "3")
    assert code == 0 and len(out.splitlines()) == 3


def test_cat_of_a_foreign_log(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "f.mcap"
    write_with_mcap_ros2(path)
    code, out, _ = run(capsys, "log", "cat", path, "--topics", "/reading")
    assert code == 0
    first = json.loads(out.splitlines()[0])
    assert first["type"] == "lab_msgs/msg/Reading"
    assert first["message"] == {"label": "r0", "values": [0.0, 0.0],
                                "where": {"x": 0.0, "y": 0.0, "z": 1.0}}


@pytest.mark.parametrize("command", [["info"], ["log", "doctor"], ["log", "cat"]])
def test_bad_inputs_give_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                  command: list[str]) -> None:
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    text = tmp_path / "text.mcap"
    text.write_text("hello world, not a log")
    json_log = tmp_path / "json.mcap"
    write_json_mcap(json_log)
    cases = [(tmp_path / "missing.mcap", "no such file"), (empty, "empty file"),
             (text, "not an MCAP file"), (json_log, "encoded as 'json'")]
    for path, why in cases:
        code, out, err = run(capsys, *command, path)
        if command == ["log", "doctor"]:
            assert code == 1 and why in out and "Traceback" not in out + err
        else:
            assert_one_line_error(code, err, str(path), why)


def test_bad_flags_give_one_line(capsys: pytest.CaptureFixture[str], synthetic_log: Path) -> None:
    code, _, err = run(capsys, "info", synthetic_log, "--bogus")
    assert code == 2
    assert_one_line_error(code, err, "unrecognized arguments: --bogus")
    code, _, err = run(capsys, "log", "cat", synthetic_log, "--start", "soon")
    assert_one_line_error(code, err, "'soon' is not a time in seconds")
    code, _, err = run(capsys, "record", "synthetic", "-o", "x.mcap", "--compression", "bz2")
    assert_one_line_error(code, err, "invalid Compression value: 'bz2'")


def test_record_synthetic_refuses_to_overwrite(capsys: pytest.CaptureFixture[str],
                                               tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    code, out, _ = run(capsys, "record", "synthetic", "-o", path, "--duration", "0.5",
                       "--width", "32", "--height", "24", "--compression", "lz4")
    assert code == 0 and "recorded" in out
    before = path.read_bytes()
    code, _, err = run(capsys, "record", "synthetic", "-o", path, "--duration", "0.5")
    assert_one_line_error(code, err, str(path), "exists")
    assert path.read_bytes() == before
    code, _, err = run(capsys, "record", "synthetic", "-o", tmp_path / "no" / "r.mcap")
    assert_one_line_error(code, err, "does not exist")


def test_demo_writes_a_new_file_each_time(capsys: pytest.CaptureFixture[str],
                                          tmp_path: Path) -> None:
    for n in (1, 2):
        code, out, _ = run(capsys, "demo", "--out-dir", tmp_path, "--max-time", "2")
        assert code == 0
        assert f"demo-{n}.mcap" in out and "log doctor: healthy" in out
        assert "metrics from the log: failed (stuck)" in out  # 2 s is too short to find it
        assert "replay: identical" in out


def test_the_installed_command_runs(tmp_path: Path, synthetic_log: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "objnav.cli.main", "info",
                             str(tmp_path / "nothing.mcap")], capture_output=True, text=True,
                            check=False)
    assert result.returncode == 1
    assert result.stderr.strip() == f"objnav: error: {tmp_path / 'nothing.mcap'}: no such file"
