"""The TF tree at one moment of a log: the latest transform of every parent -> child edge seen so
far (``/tf_static`` and every other tf2_msgs/TFMessage topic alike, as Foxglove reads them), and
the pose of any frame in any other frame of the same tree.

A picture of one moment needs no interpolation: the latest transform is what a viewer shows at
the playhead. (``replay.poses`` composes whole trajectories, interpolated as tf2 does.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from objnav.messages import convert as c
from objnav.tf import tf_message_from_msg

Matrix = npt.NDArray[np.float64]  # 4x4 homogeneous: the child frame in the parent frame


def frame_name(name: str) -> str:
    """A frame id as the tree keys it (ROS 1 bags write ``/world``)."""
    return name.strip().lstrip("/")


def pose_matrix(pose: c.Pose) -> Matrix:
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat(pose.orientation).as_matrix()
    matrix[:3, 3] = pose.position
    return matrix


class FrameTree:
    def __init__(self) -> None:
        self._parent: dict[str, tuple[str, Matrix]] = {}  # child -> (parent, child in parent)

    def add_message(self, msg: Any) -> None:
        """A tf2_msgs/TFMessage; its transforms replace the earlier ones of the same child."""
        for transform in tf_message_from_msg(msg):
            child, parent = frame_name(transform.child), frame_name(transform.parent)
            if child and parent and child != parent:
                self._parent[child] = (parent, pose_matrix(transform.pose))

    def frames(self) -> list[str]:
        """Every frame named, sorted."""
        return sorted(set(self._parent) | {parent for parent, _ in self._parent.values()})

    def _to_root(self, frame: str) -> tuple[str, Matrix]:
        """The root of ``frame``'s tree and ``frame`` in it (a loop, which no valid tree has,
        ends the walk where it closes)."""
        matrix = np.eye(4)
        seen = {frame}
        while frame in self._parent:
            parent, in_parent = self._parent[frame]
            if parent in seen:
                break
            seen.add(parent)
            matrix = in_parent @ matrix
            frame = parent
        return frame, matrix

    def lookup(self, target: str, source: str) -> Matrix | None:
        """Frame ``source`` in frame ``target``, or None when no chain of transforms joins them."""
        target, source = frame_name(target), frame_name(source)
        if target == source:
            return np.eye(4)
        root_t, target_in_root = self._to_root(target)
        root_s, source_in_root = self._to_root(source)
        if root_t != root_s:
            return None
        result: Matrix = np.linalg.inv(target_in_root) @ source_in_root
        return result
