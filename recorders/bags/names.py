"""Topic and frame names as ROS 1 and ROS 2 spell them, brought to one form for matching.

ROS 1 bags may hold ``camera/rgb/image_raw`` (a relative name recorded as is) where a ROS 2 bag
holds ``/camera/rgb/image_raw``; TF frames come as ``/world`` from ROS 1 and ``world`` from
ROS 2. Profiles may use either spelling, so everything is compared in one form.
"""

from __future__ import annotations


def topic_key(name: str) -> str:
    """``name`` with exactly one leading slash and no empty segments: the form objnav writes."""
    return "/" + "/".join(part for part in name.strip().split("/") if part)


def frame_key(name: str) -> str:
    """A TF frame id without leading slashes (tf2 dropped them; ROS 1 bags still carry them)."""
    return name.strip().lstrip("/")
