"""`objnav log view`: a sim log drawn panel for panel as the shipped Foxglove layout lays it out,
each panel holding what the log says at T, the same bytes every time, and its errors."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from objnav.cli.main import main
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.messages.annotations import annotations_from_msg
from objnav.outputs import OutputExistsError, OutputIsInputError
from objnav.paths import datasets_dir
from recorders.logwriter import LogWriter
from replay.errors import NotAnMcapError
from replay.layout import LayoutError
from replay.poses import read_poses
from replay.reader import LogReader
from replay.view import DPI, FIGURE_INCHES, PANEL, ViewError, draw_view, render_view

LAYOUT = datasets_dir() / "foxglove" / "objnav.json"
OLD_LOG = Path(__file__).parent.parent / "data" / "sim-before-tf" / "semantic-4s.mcap"
AT_S = 4.0  # the middle of the 8 s short log
AT_NS = 1_700_000_000_000_000_000 + int(AT_S * 1e9)


def layout_titles() -> list[str]:
    """The panel titles of the shipped layout, in the order its split tree lists the panels."""
    layout = json.loads(LAYOUT.read_text())

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    return [layout["configById"][panel]["foxglovePanelTitle"] for panel in leaves(layout["layout"])]


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def panel_axes(figure: Any, title: str) -> Any:
    (axes,) = [a for a in figure.axes if a.get_label() == PANEL and a.get_title(loc="left") == title]
    return axes


def line(axes: Any, label: str) -> np.ndarray[Any, Any]:
    (drawn,) = [ln for ln in axes.get_lines() if ln.get_label() == label]
    return np.column_stack([drawn.get_xdata(), drawn.get_ydata()])


def latest(log: Path, topic: str, at_ns: int) -> Any:
    with LogReader(log) as reader:
        messages = list(reader.messages([topic], end_ns=at_ns + 1))
    return messages[-1].message


def test_the_picture_has_the_layouts_panels_titled_as_it_titles_them(short_sim_log: Path,
                                                                      tmp_path: Path) -> None:
    out = tmp_path / "view.png"
    view = render_view(short_sim_log, out)
    assert png_size(out) == (FIGURE_INCHES[0] * DPI, FIGURE_INCHES[1] * DPI)
    assert list(view.titles) == layout_titles()
    assert [p.title for p in view.panels] == layout_titles()
    assert view.at_s == AT_S and view.duration_s == 8.0  # the middle by default
    # A random-search episode plans no path: the 3-D panel says so; nothing else is missing.
    notes = {p.panel_id: p.notes for p in view.panels}
    assert notes.pop("3D!scene") == ("no /plan in the log",)
    assert all(not n for n in notes.values())
    assert not list(tmp_path.glob(".*partial"))


def test_the_same_inputs_give_the_same_bytes_and_another_time_others(short_sim_log: Path,
                                                                     tmp_path: Path) -> None:
    first, second, later = tmp_path / "a.png", tmp_path / "b.png", tmp_path / "c.png"
    render_view(short_sim_log, first, at_s=2.5)
    render_view(short_sim_log, second, at_s=2.5)
    render_view(short_sim_log, later, at_s=6.0)
    assert first.read_bytes() == second.read_bytes()
    assert first.read_bytes() != later.read_bytes()


def test_another_process_with_other_hash_seeds_and_matplotlibrc_writes_the_same_bytes(
        short_sim_log: Path, tmp_path: Path) -> None:
    here, there = tmp_path / "here.png", tmp_path / "there.png"
    render_view(short_sim_log, here, at_s=AT_S)
    root = Path(__file__).resolve().parents[2]
    config = tmp_path / "mpl"
    config.mkdir()
    (config / "matplotlibrc").write_text("savefig.bbox: tight\nfont.size: 20\n"
                                         "axes.facecolor: red\n")
    env = {**os.environ, "PYTHONHASHSEED": "7", "PYTHONPATH": str(root),
           "MPLCONFIGDIR": str(config)}
    subprocess.run([sys.executable, "-m", "objnav.cli.main", "log", "view", str(short_sim_log),
                    "--at", str(AT_S), "-o", str(there)], check=True, env=env, cwd=root,
                   capture_output=True)
    assert here.read_bytes() == there.read_bytes()


def test_the_images_are_the_latest_at_t_with_the_detections_drawn(short_sim_log: Path) -> None:
    figure, _ = draw_view(short_sim_log, at_s=AT_S)
    colour = panel_axes(figure, "colour (rgb8), detections drawn")
    (shown,) = colour.get_images()
    pixels = c.image_from_msg(latest(short_sim_log, Topic.COLOR_IMAGE, AT_NS))
    assert np.array_equal(shown.get_array(), pixels)
    # The panel shows the image's bounds, whatever the labels above the boxes reach past.
    assert colour.get_xlim() == (-0.5, pixels.shape[1] - 0.5)
    assert colour.get_ylim() == (pixels.shape[0] - 0.5, -0.5)
    drawn = annotations_from_msg(latest(short_sim_log, Topic.DETECTION_ANNOTATIONS, AT_NS))
    assert drawn, "the short log sees something at 4 s"
    assert sorted(t.get_text() for t in colour.texts) == sorted(d.label for d in drawn)
    boxes = [np.column_stack([ln.get_xdata(), ln.get_ydata()]) for ln in colour.get_lines()]
    for box, annotation in zip(boxes, drawn, strict=True):
        x1, y1, x2, y2 = annotation.box
        assert np.allclose(box, [[x1, y1], [x2, y1], [x2, y2], [x1, y2], [x1, y1]])
    depth = panel_axes(figure, "depth (16UC1 mm, 0-5 m)")
    (image,) = depth.get_images()
    assert np.array_equal(image.get_array(),
                          c.image_from_msg(latest(short_sim_log, Topic.DEPTH_IMAGE, AT_NS)))
    assert image.get_cmap().name == "turbo" and image.get_clim() == (0.0, 5000.0)


def test_the_3d_panel_places_every_trajectory_in_map_through_tf(short_sim_log: Path) -> None:
    figure, _ = draw_view(short_sim_log, at_s=AT_S)
    scene = panel_axes(figure, "following TF map: grid, plan, SLAM pose, ground truth, camera "
                               "frustum")
    slam = read_poses(short_sim_log, "/slam/pose")
    assert np.allclose(line(scene, "/slam/pose so far"),
                       slam.positions[slam.stamps <= AT_NS / 1e9][:, :2])
    # /ground_truth/pose is in world; composed independently by replay.poses through the tree.
    truth = read_poses(short_sim_log, "/ground_truth/tf:map:base_link_ground_truth")
    placed = line(scene, "/ground_truth/pose so far")
    assert np.allclose(placed, truth.positions[truth.stamps <= AT_NS / 1e9][:, :2], atol=1e-9)
    with LogReader(short_sim_log) as reader:
        raw = next(m for m in reader.messages(["/ground_truth/pose"]))
    assert raw.message.header.frame_id == "world"
    assert np.linalg.norm(placed[0]) < 1e-9  # the robot starts at the map's origin
    # The frustum's apex is the camera: map -> odom -> base_link -> mount at T.
    camera = read_poses(short_sim_log, "/tf:map:camera_color_optical_frame")
    frustum = line(scene, "/camera/color/camera_info frustum (1 m)")
    assert np.allclose(frustum[0], camera.positions[camera.stamps <= AT_NS / 1e9][-1, :2])
    assert np.isnan(frustum).any()  # the edges from the apex are separate strokes
    frames = {t.get_text().strip() for t in scene.texts}
    assert {"map", "odom", "base_link", "camera_link", "camera_color_optical_frame",
            "world", "base_link_ground_truth"} <= frames
    (grid,) = scene.get_images()
    assert grid.get_array().shape[:2] == c.grid_from_msg(
        latest(short_sim_log, Topic.MAP, AT_NS)).cells.shape


def test_the_decisions_and_cmd_vel_are_the_logs(short_sim_log: Path) -> None:
    figure, _ = draw_view(short_sim_log, at_s=AT_S)
    decision = panel_axes(figure, "decision")
    reason = c.decision_from_msg(latest(short_sim_log, Topic.DECISION, AT_NS)).reason
    text = " ".join(" ".join(t.get_text().split()) for t in decision.texts)
    assert reason and " ".join(reason.split()) in text
    plot = panel_axes(figure, "cmd_vel")
    with LogReader(short_sim_log) as reader:
        commands = list(reader.messages([Topic.CMD_VEL]))
    linear = line(plot, "linear x (m/s)")
    assert len(linear) == len(commands)
    assert np.array_equal(linear[:, 1], [m.message.linear.x for m in commands])
    assert np.array_equal(line(plot, "angular z (rad/s)")[:, 1],
                          [m.message.angular.z for m in commands])


def test_a_log_from_before_the_tf_tree_leaves_out_what_it_cannot_place(tmp_path: Path) -> None:
    view = render_view(OLD_LOG, tmp_path / "old.png")
    notes = {p.panel_id: p.notes for p in view.panels}
    assert notes["Image!color"] == ("no /detections/annotations in the log",)
    assert notes["3D!scene"] == (
        "/plan: no TF from 'map' to frame 'odom'; left out",
        "/camera/color/camera_info frustum: no TF from 'map' to frame 'camera'; left out",
        "no TF in the log: the frames are not drawn")
    assert png_size(tmp_path / "old.png") == (1600, 900)


def test_a_log_of_other_topics_draws_empty_panels_with_notes(tmp_path: Path) -> None:
    log = tmp_path / "cmd.mcap"
    with LogWriter(log) as writer:
        for k in range(3):
            writer.write(Topic.CMD_VEL, c.twist_to_msg(c.Velocity(0.1 * k, 0.0)),
                         log_time_ns=10**18 + k * 10**8)
    view = render_view(log, tmp_path / "cmd.png")
    notes = {p.panel_id: p.notes for p in view.panels}
    assert notes["Image!color"] == ("no /camera/color/image_raw in the log",)
    assert notes["RawMessages!decision"] == ("no /decision in the log",)
    assert notes["Plot!cmd_vel"] == ()
    assert "no /map in the log" in notes["3D!scene"]
    bare = tmp_path / "bare.mcap"
    with LogWriter(bare) as writer:
        writer.write("/other", c.twist_to_msg(c.Velocity(0.1, 0.0)), log_time_ns=10**18)
    notes = {p.panel_id: p.notes for p in render_view(bare, tmp_path / "bare.png").panels}
    assert notes["Plot!cmd_vel"] == ("no /cmd_vel in the log",)


def test_another_layout_gives_another_picture_of_its_own_panels(short_sim_log: Path,
                                                                tmp_path: Path) -> None:
    layout = tmp_path / "mine.json"
    layout.write_text(json.dumps({
        "configById": {"Image!a": {"cameraTopic": "/camera/depth/image_raw",
                                   "foxglovePanelTitle": "depth, grey"},
                       "Map!b": {}},
        "layout": {"direction": "column", "first": "Image!a", "second": "Map!b"}}))
    figure, view = draw_view(short_sim_log, at_s=AT_S, layout=layout)
    assert view.titles == ("depth, grey", "Map!b")
    assert [p.notes for p in view.panels] == [(), ("a Map panel: not drawn by objnav",)]
    (image,) = panel_axes(figure, "depth, grey").get_images()
    assert image.get_cmap().name == "gray"  # no colour map in its settings
    assert np.array_equal(image.get_array(),
                          c.image_from_msg(latest(short_sim_log, Topic.DEPTH_IMAGE, AT_NS)))
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({"configById": {"Image!a": {"imageMode": 3}},
                                  "layout": "Image!a"}))
    with pytest.raises(LayoutError, match=r"broken\.json: a panel setting objnav cannot read"):
        draw_view(short_sim_log, layout=broken)


def test_bad_input_is_refused_before_anything_is_written(short_sim_log: Path,
                                                          tmp_path: Path) -> None:
    out = tmp_path / "view.png"
    with pytest.raises(ViewError, match=r"--at 9 s is outside the log \(0 to 8.000 s"):
        render_view(short_sim_log, out, at_s=9.0)
    not_a_log = tmp_path / "notes.txt"
    not_a_log.write_text("hello\n")
    with pytest.raises(NotAnMcapError, match=r"notes\.txt"):
        render_view(not_a_log, out)
    with pytest.raises(LayoutError, match=r"missing\.json: no such layout file"):
        render_view(short_sim_log, out, layout=tmp_path / "missing.json")
    with pytest.raises(OutputIsInputError):
        render_view(short_sim_log, short_sim_log, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    out.write_bytes(b"mine")
    with pytest.raises(OutputExistsError, match="use --force"):
        render_view(short_sim_log, out)
    assert out.read_bytes() == b"mine"
    render_view(short_sim_log, out, overwrite=True)
    assert png_size(out) == (1600, 900)


def test_the_command_writes_the_picture_and_errors_in_one_line(
        short_sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "view.png"
    assert main(["log", "view", str(short_sim_log), "--at", "1.5", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"{out}: {short_sim_log} at 1.500 s of 8.000 s, 5 panels: ")
    assert "no /plan in the log" in printed
    assert main(["log", "view", str(short_sim_log), "-o", str(out)]) == 1
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "exists (use --force to overwrite)" in error
    assert main(["log", "view", str(short_sim_log), "-o", str(out), "--force", "--at", "20"]) == 1
    assert "outside the log" in capsys.readouterr().err
