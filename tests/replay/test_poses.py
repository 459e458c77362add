"""Pose series from log topics: every pose-bearing type, TF frames composed through the tree,
one-line errors, and `objnav eval trajectory --log` giving the numbers the TUM files give."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from objnav.cli.main import main
from objnav.evaluation import Trajectory, read_tum
from objnav.messages import convert as c
from objnav.messages.typestore import message_class
from objnav.paths import datasets_dir
from recorders.logwriter import LogWriter
from replay.errors import ReplayError
from replay.poses import parse_topic_spec, read_poses

FOLDER = datasets_dir() / "tum-fr1_xyz"


def stamp_ns(t: float) -> int:
    sec = int(t)
    return sec * 1_000_000_000 + round((t - sec) * 1e9)


def pose(p: Any, q: Any) -> c.Pose:
    return c.Pose((float(p[0]), float(p[1]), float(p[2])),
                  (float(q[0]), float(q[1]), float(q[2]), float(q[3])))


def transform(ns: int, parent: str, child: str, p: Any, q: Any) -> Any:
    vector = message_class("geometry_msgs/msg/Vector3")
    quaternion = message_class("geometry_msgs/msg/Quaternion")
    return message_class("geometry_msgs/msg/TransformStamped")(
        header=c.header_to_msg(ns, parent), child_frame_id=child,
        transform=message_class("geometry_msgs/msg/Transform")(
            translation=vector(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            rotation=quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))))


def tf_message(*transforms: Any) -> Any:
    return message_class("tf2_msgs/msg/TFMessage")(transforms=list(transforms))


def stamped(ns: int, frame: str, p: Any, q: Any) -> Any:
    return c.pose_stamped_to_msg(c.StampedPose(ns, frame, pose(p, q)))


def write_tum_log(path: Path, gt: Trajectory, est: Trajectory) -> None:
    """Ground truth as /tf (ROS 1 style names with slashes), the estimate on four topics."""
    covariance = message_class("geometry_msgs/msg/PoseWithCovariance")
    with_cov = message_class("geometry_msgs/msg/PoseWithCovarianceStamped")
    path_msg = message_class("nav_msgs/msg/Path")
    with LogWriter(path) as log:
        for t, p, q in zip(gt.stamps, gt.positions, gt.quaternions, strict=True):
            ns = stamp_ns(float(t))
            log.write("/tf", tf_message(transform(ns, "/world", "/kinect", p, q),
                                        transform(ns, "/world", "/other", p * 2, q)), ns)
        poses = []
        for t, p, q in zip(est.stamps, est.positions, est.quaternions, strict=True):
            ns = stamp_ns(float(t))
            # Log times a little after the stamps: the series must follow the header stamps.
            log.write("/slam/pose", stamped(ns, "world", p, q), ns + 7_000_000)
            log.write("/odom", c.odometry_to_msg(c.Odometry(ns, pose(p, q))), ns + 7_000_000)
            log.write("/amcl_pose", with_cov(header=c.header_to_msg(ns, "map"),
                                             pose=covariance(pose=c.pose_to_msg(pose(p, q)),
                                                             covariance=np.zeros(36))), ns)
            poses.append(stamped(ns, "world", p, q))
            if len(poses) in (10, len(est)):  # a partial path first, then the whole one
                log.write("/trajectory", path_msg(header=c.header_to_msg(ns, "world"),
                                                  poses=list(poses)), ns)
        first = stamp_ns(float(est.stamps[0]))
        log.write("/cmd_vel", c.twist_to_msg(c.Velocity(0.1, 0.0)), first)
        # A second, unconnected TF tree.
        log.write("/tf", tf_message(transform(first, "lab", "marker", (1, 0, 0), (0, 0, 0, 1))), first)


@pytest.fixture(scope="module")
def tum_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("poses") / "tum.mcap"
    write_tum_log(path, read_tum(FOLDER / "groundtruth.txt"), read_tum(FOLDER / "rgbdslam.txt"))
    return path


def assert_same_poses(a: Trajectory, b: Trajectory) -> None:
    assert len(a) == len(b)
    np.testing.assert_allclose(a.stamps, b.stamps, rtol=0, atol=2e-9)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.quaternions, b.quaternions)


def test_every_pose_type_gives_the_estimate_back(tum_log: Path) -> None:
    est = read_tum(FOLDER / "rgbdslam.txt")
    for topic in ("/slam/pose", "/odom", "/amcl_pose", "/trajectory"):
        series = read_poses(tum_log, topic)
        assert_same_poses(series, est)
        assert series.source == f"{tum_log}:{topic}"


def test_tf_by_child_and_parent(tum_log: Path) -> None:
    gt = read_tum(FOLDER / "groundtruth.txt")
    assert_same_poses(read_poses(tum_log, "/tf:world->kinect"), gt)
    assert_same_poses(read_poses(tum_log, "/tf:/world->/kinect"), gt)
    assert_same_poses(read_poses(tum_log, "/tf:world:kinect"), gt)
    assert_same_poses(read_poses(tum_log, "/tf:kinect"), gt)
    other = read_poses(tum_log, "/tf:other")
    np.testing.assert_array_equal(other.positions, gt.positions * 2)
    # Siblings under /world: other in kinect's frame is inv(T_wk) T_wo = (R, R^T p).
    sibling = read_poses(tum_log, "/tf:kinect->other")
    rotations = Rotation.from_quat(gt.quaternions)
    np.testing.assert_allclose(sibling.positions, rotations.inv().apply(gt.positions), atol=1e-12)
    np.testing.assert_allclose(Rotation.from_quat(sibling.quaternions).magnitude(), 0, atol=1e-7)


def test_the_cli_gives_the_same_numbers_from_the_log(tum_log: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    def evaluate(*args: object) -> dict[str, Any]:
        code = main(["eval", "trajectory", "--json", *(str(a) for a in args)])
        out, err = capsys.readouterr()
        assert code == 0, err
        result: dict[str, Any] = json.loads(out)
        return result

    files = evaluate("--gt", FOLDER / "groundtruth.txt", "--est", FOLDER / "rgbdslam.txt")
    from_log = evaluate("--log", tum_log, "--gt-topic", "/tf:world->kinect",
                        "--est-topic", "/slam/pose")
    mixed = evaluate("--log", tum_log, "--gt", FOLDER / "groundtruth.txt", "--est-topic", "/odom")
    assert from_log["ate"]["rmse"] == pytest.approx(0.013473, abs=5e-7)
    for result in (from_log, mixed):
        for key in ("ate", "association"):
            assert result[key] == pytest.approx(files[key], abs=1e-9)
        for kind in ("per_frame", "per_second"):
            for part in ("translation_m", "rotation_deg"):
                assert result["rpe"][kind][part] == pytest.approx(files["rpe"][kind][part], abs=1e-9)
    assert from_log["gt"]["source"] == f"{tum_log}:/tf:world->kinect"


def test_errors_name_the_log_topic_and_type(tum_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cases = [
        ("/missing", ["no topic /missing", "/slam/pose"]),
        ("/cmd_vel", ["/cmd_vel is geometry_msgs/msg/Twist, which carries no pose", "PoseStamped"]),
        ("/tf", ["name the frame as /tf:PARENT->CHILD"]),
        ("/tf:camera", ["no transform to child frame 'camera'", "kinect"]),
        ("/tf:kinect->marker", ["no chain of transforms from 'kinect' to 'marker'"]),
        ("/tf:kinect->nowhere", ["no frame 'nowhere'", "kinect, lab, marker"]),
        ("/odom:base", ["frames (:base) only apply to tf2_msgs/msg/TFMessage"]),
    ]
    for spec, fragments in cases:
        with pytest.raises(ReplayError) as caught:
            read_poses(tum_log, spec)
        assert str(caught.value).startswith(str(tum_log)), caught.value
        for fragment in fragments:
            assert fragment in str(caught.value), caught.value
        code = main(["eval", "trajectory", "--log", str(tum_log), "--gt-topic", spec,
                     "--est-topic", "/slam/pose"])
        _, err = capsys.readouterr()
        assert code == 1 and len(err.strip().splitlines()) == 1 and str(tum_log) in err


def test_topic_specs() -> None:
    assert parse_topic_spec("/tf:world->kinect") == parse_topic_spec(" /tf:/world -> /kinect ")
    spec = parse_topic_spec("/tf:odom->base-link")
    assert (spec.topic, spec.parent, spec.child) == ("/tf", "odom", "base-link")
    assert parse_topic_spec("/tf:kinect").parent is None
    assert str(parse_topic_spec("/slam/pose")) == "/slam/pose"
    assert parse_topic_spec("/tf:/world:/kinect") == parse_topic_spec("/tf:world->kinect")
    with pytest.raises(ReplayError, match="not a topic"):
        parse_topic_spec("/tf:a->b->c")
    with pytest.raises(ReplayError, match="not a topic"):
        parse_topic_spec(":child")
    # An unquoted /tf:world->kinect reaches us as /tf:world- (the shell took '>kinect').
    with pytest.raises(ReplayError, match=r"cut at '>'.*/tf:world:CHILD"):
        parse_topic_spec("/tf:world-")


# --- a TF tree: map -> odom (1 Hz, moving) -> base (10 Hz) -> camera (static) ----------------

def map_odom(t: float) -> tuple[np.ndarray, Rotation]:
    # Linear in translation, constant yaw rate: what linear interpolation and slerp give exactly.
    return np.array([0.1 * t, -0.05 * t, 0.0]), Rotation.from_euler("z", 0.05 * t)


def odom_base(t: float) -> tuple[np.ndarray, Rotation]:
    return np.array([np.cos(t), np.sin(t), 0.0]), Rotation.from_euler("z", t)


BASE_CAMERA = (np.array([0.2, 0.0, 0.5]), Rotation.from_euler("xyz", [-90, 0, -90], degrees=True))
MAP_LANDMARK = (np.array([3.0, 1.0, 0.0]), Rotation.from_euler("z", 90, degrees=True))
START = 1000.0


def matrix(p: np.ndarray, r: Rotation) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = r.as_matrix()
    m[:3, 3] = p
    return m


def write_tree_log(path: Path) -> None:
    with LogWriter(path) as log:
        static = tf_message(
            transform(stamp_ns(START), "base", "camera", BASE_CAMERA[0], BASE_CAMERA[1].as_quat()),
            transform(stamp_ns(START), "map", "landmark", MAP_LANDMARK[0], MAP_LANDMARK[1].as_quat()))
        log.write("/tf_static", static, stamp_ns(START))
        for k in range(61):  # 0 .. 6 s
            t = k / 10
            ns = stamp_ns(START + t)
            transforms = [transform(ns, "odom", "base", *_pq(odom_base(t)))]
            if k % 10 == 0 and t <= 5:  # map -> odom only up to 5 s
                transforms.append(transform(ns, "map", "odom", *_pq(map_odom(t))))
            log.write("/tf", tf_message(*transforms), ns)


def _pq(pr: tuple[np.ndarray, Rotation]) -> tuple[np.ndarray, np.ndarray]:
    return pr[0], pr[1].as_quat()


def expected_map_camera(t: float) -> np.ndarray:
    product: np.ndarray = matrix(*map_odom(t)) @ matrix(*odom_base(t)) @ matrix(*BASE_CAMERA)
    return product


def poses_of(series: Trajectory) -> np.ndarray:
    return series.matrices()


def test_tf_chains_are_composed_and_interpolated(tmp_path: Path,
                                                 caplog: pytest.LogCaptureFixture) -> None:
    path = tmp_path / "tree.mcap"
    write_tree_log(path)
    with caplog.at_level(logging.WARNING, logger="replay"):
        series = read_poses(path, "/tf:map->camera")
    # Sampled at the 10 Hz odom -> base stamps, those after map -> odom's last (5 s) left out.
    assert len(series) == 51
    assert any("10 of 61 stamps of odom->base" in r.getMessage() for r in caplog.records)
    times = series.stamps - START
    np.testing.assert_allclose(times, np.arange(51) / 10, atol=1e-6)
    expected = np.array([expected_map_camera(float(t)) for t in np.round(times, 1)])
    np.testing.assert_allclose(poses_of(series), expected, atol=1e-6)

    # Up the tree and across it: camera in odom, and camera seen from the landmark.
    in_odom = read_poses(path, "/tf:odom->camera")
    assert len(in_odom) == 61
    np.testing.assert_allclose(
        poses_of(in_odom)[25], matrix(*odom_base(2.5)) @ matrix(*BASE_CAMERA), atol=1e-9)
    from_landmark = read_poses(path, "/tf:landmark->camera")
    np.testing.assert_allclose(
        poses_of(from_landmark)[30],
        np.linalg.inv(matrix(*MAP_LANDMARK)) @ expected_map_camera(3.0), atol=1e-6)
    # The inverse direction: map seen from the camera.
    inverse = read_poses(path, "/tf:camera->map")
    np.testing.assert_allclose(poses_of(inverse)[12], np.linalg.inv(expected_map_camera(1.2)),
                               atol=1e-6)


def test_a_static_only_chain_is_not_a_trajectory(tmp_path: Path) -> None:
    path = tmp_path / "tree.mcap"
    write_tree_log(path)
    with pytest.raises(ReplayError, match="every transform from 'landmark' to 'map' is static"):
        read_poses(path, "/tf:landmark->map")
