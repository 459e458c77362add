"""Verify tells floating-point rounding (another CPU's vector kernels) from a divergence: the
rule on decoded messages, and the command's verdict and exit code on a log whose SLAM poses
were recorded with other last digits."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from objnav.cli.main import main
from objnav.messages import Topic
from objnav.messages.typestore import typestore
from replay.reader import LogMessage
from replay.rounding import RELATIVE_TOLERANCE, rounding_difference
from tests.replay.rewrite import rewritten


def test_numbers_within_the_tolerance_differ_by_rounding_only() -> None:
    pose = {"position": {"x": 0.1605308676719370, "y": -2.0}, "frame_id": "map", "n": [1, 2]}
    ulp_off = {"position": {"x": math.nextafter(0.1605308676719370, 1.0), "y": -2.0},
               "frame_id": "map", "n": [1, 2]}
    assert rounding_difference(pose, pose) == 0.0
    assert rounding_difference(pose, ulp_off) == pytest.approx(math.ulp(0.16), rel=1)
    big = {"x": 1e6}
    assert rounding_difference(big, {"x": 1e6 * (1 + RELATIVE_TOLERANCE / 2)}) is not None
    assert rounding_difference(big, {"x": 1e6 * (1 + 2 * RELATIVE_TOLERANCE)}) is None


@pytest.mark.parametrize("other", [
    {"position": {"x": 0.2, "y": -2.0}, "frame_id": "map", "n": [1, 2]},  # a real change
    {"position": {"x": 0.1, "y": -2.0}, "frame_id": "odom", "n": [1, 2]},  # a string
    {"position": {"x": 0.1, "y": -2.0}, "frame_id": "map", "n": [1, 3]},  # an integer
    {"position": {"x": 0.1, "y": -2.0}, "frame_id": "map", "n": [1]},  # a length
    {"position": {"x": 0.1}, "frame_id": "map", "n": [1, 2]},  # a field
    {"position": {"x": 0.1, "y": -2.0}, "frame_id": "map", "n": [1.0, 2]},  # a type
])
def test_anything_but_a_number_in_its_last_digits_is_a_difference(other: dict[str, object]) -> None:
    pose = {"position": {"x": 0.1, "y": -2.0}, "frame_id": "map", "n": [1, 2]}
    assert rounding_difference(pose, other) is None


def _nudged_poses(source: Path, destination: Path, by: float) -> Path:
    store = typestore()

    def nudge(message: LogMessage) -> bytes:
        if message.topic != Topic.SLAM_POSE:
            return bytes(message.data)
        pose = store.deserialize_cdr(bytes(message.data), message.msgtype)
        pose.pose.position.x = pose.pose.position.x + by * max(1.0, abs(pose.pose.position.x))
        return bytes(store.serialize_cdr(pose, message.msgtype))
    return rewritten(source, destination, nudge)


def test_verify_accepts_rounding_unless_exact(short_sim_log: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    rounded = _nudged_poses(short_sim_log, tmp_path / "rounded.mcap", 1e-15)
    assert main(["replay", str(rounded), "--verify"]) == 0
    out = capsys.readouterr().out
    assert "identical up to floating-point rounding" in out and Topic.SLAM_POSE in out
    assert main(["replay", str(rounded), "--verify", "--exact"]) == 1
    assert "--exact: not accepted" in capsys.readouterr().out
    moved = _nudged_poses(short_sim_log, tmp_path / "moved.mcap", 1e-6)
    assert main(["replay", str(moved), "--verify"]) == 1
    assert "first divergence: mismatch on /slam/pose" in capsys.readouterr().out
    assert main(["replay", str(rounded), str(short_sim_log), "--verify"]) == 0
    assert "1 of 2 logs replay identically, 1 up to floating-point rounding" in capsys.readouterr().out
    assert main(["replay", str(rounded), str(short_sim_log), "--verify", "--exact"]) == 1
