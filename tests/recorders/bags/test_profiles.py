"""Topic-mapping profiles: the shipped ones, the TOML round trip, and one-line validation errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.messages import Topic
from recorders.bags.errors import ProfileError
from recorders.bags.profiles import (
    Profile,
    TfPose,
    TopicMap,
    describe_profile,
    dump_profile,
    load_profile,
    load_profile_file,
    parse_profile,
    shipped_profile_names,
    shipped_profiles,
)


def test_the_shipped_profiles_map_what_their_set_ups_publish() -> None:
    assert shipped_profile_names() == ("gazebo", "realsense", "tum-rgbd", "turtlebot3-kinect")
    turtlebot = load_profile("turtlebot3-kinect")
    mapped = {m.source: m.target for m in turtlebot.topics}
    assert mapped["/camera/rgb/image_raw"] is Topic.COLOR_IMAGE
    assert mapped["/camera/depth_registered/image_raw"] is Topic.DEPTH_IMAGE
    assert mapped["/camera/rgb/camera_info"] is Topic.CAMERA_INFO
    assert mapped["/odom"] is Topic.ODOM
    assert mapped["/mask_rcnn/result"] is Topic.DETECTIONS
    assert "/tf" in turtlebot.keep
    realsense = {m.source: m.target for m in load_profile("realsense").topics}
    assert realsense["/camera/color/image_raw"] is Topic.COLOR_IMAGE
    assert realsense["/camera/aligned_depth_to_color/image_raw"] is Topic.DEPTH_IMAGE
    assert realsense["/camera/color/camera_info"] is Topic.CAMERA_INFO
    tum = load_profile("tum-rgbd")
    assert {m.source: m.target for m in tum.topics} == {
        "/camera/rgb/image_color": Topic.COLOR_IMAGE, "/camera/depth/image": Topic.DEPTH_IMAGE,
        "/camera/rgb/camera_info": Topic.CAMERA_INFO}
    assert tum.tf_poses == (TfPose(Topic.GROUND_TRUTH_POSE, "world", "kinect"),)
    assert tum.needed_topics[-2:] == ("/tf", "/tf_static")
    gazebo = {m.source: m.target for m in load_profile("gazebo").topics}
    assert gazebo["/camera/image_raw"] is Topic.COLOR_IMAGE and gazebo["/odom"] is Topic.ODOM


@pytest.mark.parametrize("profile", shipped_profiles(), ids=lambda p: p.name)
def test_every_profile_survives_the_toml_round_trip(profile: Profile) -> None:
    again = parse_profile(dump_profile(profile), "again.toml")
    assert again == profile
    assert dump_profile(again) == dump_profile(profile)


def test_a_written_profile_reads_back_equal_including_odd_strings() -> None:
    profile = Profile(
        name="mine", description='a "quoted" \\ description',
        topics=(TopicMap("/a/b", Topic.COLOR_IMAGE), TopicMap("/c", Topic.ODOM)),
        tf_poses=(TfPose(Topic.SLAM_POSE, "map", "base_link"),),
        tf_topics=("/robot/tf",), tf_static_topics=("/robot/tf_static",), keep=("/scan",),
        keep_unmapped=True)
    assert parse_profile(dump_profile(profile), "x") == profile


def test_topic_and_frame_names_are_accepted_with_or_without_leading_slashes() -> None:
    profile = parse_profile(
        'name = "n"\nkeep = ["scan"]\n[[topics]]\nsource = "camera//rgb/image_raw"\n'
        'target = "camera/color/image_raw"\n[[tf_poses]]\ntarget = "ground_truth/pose"\n'
        'parent = "/world"\nchild = "/kinect"\n', "n.toml")
    assert profile.topics == (TopicMap("/camera/rgb/image_raw", Topic.COLOR_IMAGE),)
    assert profile.tf_poses == (TfPose(Topic.GROUND_TRUTH_POSE, "world", "kinect"),)
    assert profile.keep == ("/scan",)


BAD_PROFILES = [
    ('name = "x"\ncolour = 1\n[[topics]]\nsource = "/a"\ntarget = "/odom"\n',
     "bad.toml: colour: unknown key"),
    ('name = "x"\n[[topics]]\nsource = "/a"\ntarget = "/odom"\n[[topics]]\nsorce = "/b"\n'
     'target = "/odom"\n', "bad.toml: topics[1].sorce: unknown key (known: source, target)"),
    ('name = "x"\n[[topics]]\nsource = "/a"\ntarget = "/camera/rgb"\n',
     "bad.toml: topics[0].target: '/camera/rgb' is not an import target"),
    ('name = "x"\n[[topics]]\nsource = "/a"\ntarget = "/decision"\n',
     "bad.toml: topics[0].target: '/decision' is not an import target"),
    ('name = "x"\n[[topics]]\ntarget = "/odom"\n', "bad.toml: topics[0].source: missing"),
    ('[[topics]]\nsource = "/a"\ntarget = "/odom"\n', "bad.toml: name: missing"),
    ('name = "x"\n[[topics]]\nsource = "/a"\ntarget = "/odom"\n[[topics]]\nsource = "a"\n'
     'target = "/plan"\n', "bad.toml: topics[1].source: /a is mapped twice"),
    ('name = "x"\nkeep_unmapped = "yes"\nkeep = ["/a"]\n',
     "bad.toml: keep_unmapped: expected true or false, got 'yes'"),
    ('name = "x"\n[[tf_poses]]\ntarget = "/camera/color/image_raw"\nparent = "a"\nchild = "b"\n',
     "bad.toml: tf_poses[0].target: '/camera/color/image_raw' is not an import target"),
    ('name = "x"\n[[tf_poses]]\ntarget = "/slam/pose"\nparent = "/a"\nchild = "a"\n',
     "bad.toml: tf_poses[0].child: the same frame as parent ('a')"),
    ('name = "x"\nkeep = ["/a"]\n[[topics]]\nsource = "/a"\ntarget = "/odom"\n',
     "bad.toml: keep: /a is also a [[topics]] source"),
    ('name = "x"\n', "bad.toml: topics: the profile maps nothing"),
    ('name = "x"\n[[topics]\n', "bad.toml: does not parse as TOML"),
    ('name = "x"\ntf_topics = "/tf"\nkeep = ["/a"]\n', "bad.toml: tf_topics: expected a list"),
]


@pytest.mark.parametrize(("text", "message"), BAD_PROFILES)
def test_bad_profiles_are_one_line_errors_naming_file_and_key(text: str, message: str) -> None:
    with pytest.raises(ProfileError) as caught:
        parse_profile(text, "bad.toml")
    assert str(caught.value).startswith(message), str(caught.value)
    assert "\n" not in str(caught.value)


def test_profile_files_and_names_that_do_not_exist(tmp_path: Path) -> None:
    with pytest.raises(ProfileError, match=r"unknown profile 'kinect2' \(shipped: gazebo, "):
        load_profile("kinect2")
    with pytest.raises(ProfileError, match=r"nope\.toml: no such profile file"):
        load_profile_file(tmp_path / "nope.toml")
    with pytest.raises(ProfileError, match="is a directory"):
        load_profile_file(tmp_path)
    mine = tmp_path / "mine.toml"
    mine.write_text('name = "mine"\n[[topics]]\nsource = "/cam"\ntarget = "/camera/color/image_raw"\n')
    assert load_profile_file(mine).path == mine


def test_describe_lists_every_mapping() -> None:
    lines = describe_profile(load_profile("tum-rgbd"))
    assert lines[0].startswith("tum-rgbd: TUM RGB-D")
    assert "  /camera/depth/image -> /camera/depth/image_raw" in lines
    assert "  /tf /tf_static (world -> kinect) -> /ground_truth/pose" in lines
    assert lines[-1] == "  other topics: skipped"
