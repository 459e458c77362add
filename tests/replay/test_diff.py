"""objnav diff: poses (ATE) and maps (IoU) next to the decisions."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from objnav.cli.main import main
from objnav.messages import Topic
from objnav.messages import convert as c
from recorders.logwriter import LogWriter
from replay.diff import compare_maps
from replay.reader import LogReader


def diff_json(a: Path, b: Path, capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    capsys.readouterr()
    assert main(["diff", str(a), str(b), "--json"]) == 0
    result: dict[str, object] = json.loads(capsys.readouterr().out)
    return result


def test_an_identical_replay_has_no_pose_or_map_difference(short_sim_log: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    same = tmp_path / "same.mcap"
    assert main(["replay", str(short_sim_log), "-o", str(same)]) == 0
    result = diff_json(short_sim_log, same, capsys)
    poses = {(p["estimate"], p["reference"]): p for p in result["poses"]}  # type: ignore[attr-defined]
    between = poses[("B /slam/pose", "A /slam/pose")]
    assert between["ate_rmse_m"] == pytest.approx(0.0, abs=1e-9) and between["pairs"] == 41
    truth_a = poses[("A /slam/pose", "A /ground_truth/pose")]
    truth_b = poses[("B /slam/pose", "B /ground_truth/pose")]
    assert truth_a["ate_rmse_m"] == truth_b["ate_rmse_m"] > 0
    maps = result["maps"]
    assert maps["occupied_iou"] == 1.0 and maps["agreement"] == 1.0  # type: ignore[index]
    assert maps["known_both"] == maps["known_a"] == maps["known_b"] > 0  # type: ignore[index]
    assert result["open_loop"] is True and result["replayed"] == "B"


def test_a_changed_mount_moves_poses_and_maps(short_sim_log: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    tilted = tmp_path / "tilted.mcap"
    assert main(["replay", str(short_sim_log), "--set", "camera.pitch_rad=0.2",
                 "-o", str(tilted)]) == 0
    result = diff_json(short_sim_log, tilted, capsys)
    between = result["poses"][0]  # type: ignore[index]
    assert between["estimate"] == "B /slam/pose" and between["ate_rmse_m"] > 1e-4
    assert 0.0 < result["maps"]["occupied_iou"] < 1.0  # type: ignore[index]
    assert main(["diff", str(short_sim_log), str(tilted)]) == 0
    text = capsys.readouterr().out
    assert "is an open-loop replay" in text
    assert "poses: ATE of B /slam/pose against A /slam/pose: RMSE" in text
    assert "maps: occupied IoU" in text


def test_logs_without_poses_or_maps_say_so(short_sim_log: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    decisions_only = tmp_path / "decisions.mcap"
    with LogReader(short_sim_log) as reader, LogWriter(decisions_only) as writer:
        for message in reader.raw_messages([Topic.DECISION, Topic.ODOM]):
            writer.write_serialized(message.topic, message.msgtype, message.data,
                                    message.log_time_ns)
    result = diff_json(decisions_only, short_sim_log, capsys)
    assert result["maps"] is None and result["open_loop"] is False
    assert result["decisions"]["changed"] == 0  # type: ignore[index]
    assert result["notes"] == ["no /slam/pose in A: poses not compared",
                               "no /map in A: maps not compared"]
    # B's own trajectory is still scored against its ground truth.
    assert [p["estimate"] for p in result["poses"]] == ["B /slam/pose"]  # type: ignore[attr-defined]


def grid(cells: list[list[int]], x0: float) -> c.Grid:
    return c.Grid(0, "map", 0.5, c.Pose((x0, 0.0, 0.0)), np.array(cells, dtype=np.int8))


def test_maps_are_compared_where_both_know_the_cell_in_the_map_frame() -> None:
    # B starts one cell to the right of A: B's column 0 is A's column 1.
    a = grid([[100, 0, 100, -1],
              [0, 100, 0, 0]], 0.0)
    b = grid([[0, 100, 100],
              [100, 0, -1]], 0.5)
    result = compare_maps(a, b)
    # Cells both know: A's (0,1) (0,2) (0,3)? no: (0,3) is unknown in A; (1,1) (1,2) (1,3)? B's
    # (1,2) is unknown: so (0,1), (0,2), (1,1), (1,2).
    assert result.known_both == 4
    # Occupied there: A at (0,2), (1,1); B at (0,2) [its (0,1)], (1,1) [its (1,0)].
    assert result.occupied_a == 2 and result.occupied_b == 2
    assert result.occupied_iou == 1.0 and result.agreement == 1.0
    empty = compare_maps(grid([[0]], 0.0), grid([[0]], 5.0))
    assert empty.known_both == 0 and math.isnan(empty.occupied_iou)
