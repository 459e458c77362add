from __future__ import annotations

import pytest

from objnav.messages import TOPICS, UnknownMessageType, deserialize, message_class, msgdef, serialize
from objnav.messages.typestore import packaged_definitions


def test_every_contract_type_is_known() -> None:
    for spec in TOPICS:
        assert message_class(spec.msgtype).__msgtype__ == spec.msgtype
        assert msgdef(spec.msgtype)


def test_packaged_definitions_cover_vision_and_objnav_messages() -> None:
    names = set(packaged_definitions())
    for wanted in ("vision_msgs/msg/Detection2DArray", "vision_msgs/msg/Detection2D",
                   "vision_msgs/msg/ObjectHypothesisWithPose", "vision_msgs/msg/BoundingBox2D",
                   "vision_msgs/msg/Pose2D", "objnav_msgs/msg/Decision",
                   "objnav_msgs/msg/CorpusFrame", "objnav_msgs/msg/Candidate"):
        assert wanted in names


def test_msgdef_is_self_contained_for_independent_parsers() -> None:
    text = msgdef("vision_msgs/msg/Detection2DArray")
    for dependency in ("MSG: vision_msgs/Detection2D", "MSG: vision_msgs/BoundingBox2D",
                       "MSG: geometry_msgs/PoseWithCovariance", "MSG: std_msgs/Header"):
        assert dependency in text


def test_decision_mode_constants_match_the_enum() -> None:
    from objnav.messages.convert import DecisionMode

    decision = message_class("objnav_msgs/msg/Decision")
    for mode in DecisionMode:
        assert getattr(decision, f"MODE_{mode.name}") == mode.value


def test_unknown_type_is_a_clear_error() -> None:
    with pytest.raises(UnknownMessageType, match="no_msgs/msg/Nothing"):
        message_class("no_msgs/msg/Nothing")
    with pytest.raises(UnknownMessageType):
        deserialize(b"\x00\x01\x00\x00", "no_msgs/msg/Nothing")
    with pytest.raises(UnknownMessageType):
        serialize(object())
