"""Trajectory evaluation as the TUM RGB-D benchmark tools and evo compute it.

``trajectory`` holds poses and reads/writes TUM files, ``associate`` pairs stamps (TUM's greedy
association or evo's nearest-stamp one), ``align`` is Umeyama (SE(3), Sim(3) or none),
``metrics`` the absolute trajectory error and relative pose errors, ``plot`` the picture.
"""

from objnav.evaluation.align import Alignment, AlignmentMethod, align
from objnav.evaluation.associate import AssociationMethod, Matches, associate
from objnav.evaluation.errors import EvaluationError
from objnav.evaluation.metrics import (
    AteResult,
    RpeDefinition,
    RpeResult,
    RpeUnit,
    Statistics,
    TrajectoryEvaluation,
    absolute_trajectory_error,
    evaluate_trajectories,
    relative_pose_error_evo,
    relative_pose_error_tum,
)
from objnav.evaluation.trajectory import Trajectory, format_tum, parse_tum, read_tum, write_tum

__all__ = [
    "Alignment",
    "AlignmentMethod",
    "AssociationMethod",
    "AteResult",
    "EvaluationError",
    "Matches",
    "RpeDefinition",
    "RpeResult",
    "RpeUnit",
    "Statistics",
    "Trajectory",
    "TrajectoryEvaluation",
    "absolute_trajectory_error",
    "align",
    "associate",
    "evaluate_trajectories",
    "format_tum",
    "parse_tum",
    "read_tum",
    "relative_pose_error_evo",
    "relative_pose_error_tum",
    "write_tum",
]
