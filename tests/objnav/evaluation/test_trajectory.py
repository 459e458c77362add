"""TUM files: reading what the tools read, writing what reads back the same, one-line errors."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from objnav.evaluation import EvaluationError, Trajectory, format_tum, parse_tum, read_tum, write_tum
from objnav.paths import datasets_dir


def test_reads_comments_blank_lines_commas_tabs_and_crlf() -> None:
    text = ("# ground truth\n"
            "\n"
            "1.0 0 0 0 0 0 0 1\r\n"
            "   \n"
            "2.0,1.5,0,0,0,0,0,1\n"
            "3.0\t2.5\t0\t0\t0\t0\t0\t1\n"
            "  # an indented comment\n")
    trajectory = parse_tum(text, "t.txt")
    assert trajectory.stamps.tolist() == [1.0, 2.0, 3.0]
    assert trajectory.positions[:, 0].tolist() == [0.0, 1.5, 2.5]
    assert trajectory.source == "t.txt"


def test_unsorted_lines_are_sorted_and_the_last_of_a_repeated_stamp_wins(
        caplog: pytest.LogCaptureFixture) -> None:
    text = ("3 3 0 0 0 0 0 1\n"
            "1 1 0 0 0 0 0 1\n"
            "2 2 0 0 0 0 0 1\n"
            "1 9 0 0 0 0 0 1\n")  # stamp 1 again: like the TUM tools' dict, this one counts
    with caplog.at_level(logging.WARNING, logger="objnav.evaluation"):
        trajectory = parse_tum(text, "dup.txt")
    assert trajectory.stamps.tolist() == [1.0, 2.0, 3.0]
    assert trajectory.positions[:, 0].tolist() == [9.0, 2.0, 3.0]
    assert any("dup.txt: 1 repeated stamps" in r.getMessage() for r in caplog.records)


def test_quaternion_order_is_x_y_z_w() -> None:
    half = np.sqrt(0.5)
    # A quarter turn about z: qz = qw = sqrt(1/2) in TUM's qx qy qz qw order.
    trajectory = parse_tum(f"0 1 2 3 0 0 {half} {half}\n", "q.txt")
    m = trajectory.matrices()[0]
    np.testing.assert_allclose(m[:3, :3] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m[:3, 3], [1.0, 2.0, 3.0])
    # Unnormalised quaternions are normalised; all zeros mean no rotation, as in both tools.
    scaled = parse_tum(f"0 0 0 0 0 0 {3 * half} {3 * half}\n", "q.txt").matrices()[0]
    np.testing.assert_allclose(scaled[:3, :3], m[:3, :3], atol=1e-12)
    np.testing.assert_allclose(parse_tum("0 0 0 0 0 0 0 0\n", "z.txt").matrices()[0], np.eye(4))


def test_round_trip_is_exact(tmp_path: Path) -> None:
    source = read_tum(datasets_dir() / "tum-fr1_xyz" / "rgbdslam.txt")
    path = tmp_path / "copy.txt"
    write_tum(source, path)
    again = read_tum(path)
    for field in ("stamps", "positions", "quaternions"):
        np.testing.assert_array_equal(getattr(again, field), getattr(source, field))
    assert path.read_text().startswith("# timestamp tx ty tz qx qy qz qw\n")
    random_values = np.random.default_rng(3).normal(size=(50, 7))
    made = Trajectory.from_samples(np.cumsum(np.random.default_rng(4).uniform(0.01, 0.1, 50)) + 1e9,
                                   random_values[:, :3], random_values[:, 3:], "made")
    back = parse_tum(format_tum(made), "made.txt")
    np.testing.assert_array_equal(back.stamps, made.stamps)
    np.testing.assert_array_equal(back.positions, made.positions)
    np.testing.assert_array_equal(back.quaternions, made.quaternions)


def test_write_refuses_an_existing_file_unless_asked(tmp_path: Path) -> None:
    trajectory = parse_tum("1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n", "t")
    path = tmp_path / "out.txt"
    path.write_text("keep me")
    with pytest.raises(EvaluationError, match="exists"):
        write_tum(trajectory, path)
    assert path.read_text() == "keep me"
    write_tum(trajectory, path, overwrite=True)
    assert read_tum(path).stamps.tolist() == [1.0, 2.0]
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no partial file left


@pytest.mark.parametrize(("line", "fragment"), [
    ("1 2 3 4 5 6 7", ":3: 7 values; a TUM line holds 8"),
    ("1 2 3 4 5 6 7 8 9", ":3: 9 values"),
    ("1 2 3 x 5 6 7 8", ":3: 'x' is not a number"),
    ("1 2 3 nan 0 0 0 1", ":3: 'nan' is not a finite number"),
    ("1", ":3: 1 values"),
])
def test_a_malformed_line_is_named_by_file_and_line(tmp_path: Path, line: str, fragment: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(f"# header\n0 0 0 0 0 0 0 1\n{line}\n")
    with pytest.raises(EvaluationError) as caught:
        read_tum(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:3: ") and fragment in message
    assert "\n" not in message


def test_empty_missing_and_binary_files(tmp_path: Path) -> None:
    empty = tmp_path / "empty.txt"
    empty.write_text("# nothing\n\n")
    with pytest.raises(EvaluationError, match=r"empty\.txt: no poses"):
        read_tum(empty)
    with pytest.raises(EvaluationError, match=r"missing\.txt: no such file"):
        read_tum(tmp_path / "missing.txt")
    binary = tmp_path / "b.txt"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(EvaluationError, match=r"b\.txt: not a text file"):
        read_tum(binary)


def test_the_dataclass_checks_its_invariants() -> None:
    with pytest.raises(EvaluationError, match="strictly increasing"):
        Trajectory(np.array([2.0, 1.0]), np.zeros((2, 3)), np.zeros((2, 4)), "t")
    with pytest.raises(EvaluationError, match="shapes"):
        Trajectory(np.array([1.0, 2.0]), np.zeros((2, 2)), np.zeros((2, 4)), "t")
