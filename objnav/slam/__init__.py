"""RGB-D SLAM front end: ORB visual odometry with keyframes, wheel odometry or a motion model as prior
and fallback."""

from objnav.slam.errors import SlamError
from objnav.slam.odometry import (
    LATEST_SLAM,
    Keyframe,
    Prior,
    RgbdOdometry,
    SlamConfig,
    SlamRevision,
    TrackingStatus,
    TrackResult,
)

__all__ = ["LATEST_SLAM", "Keyframe", "Prior", "RgbdOdometry", "SlamConfig", "SlamError", "SlamRevision",
           "TrackResult", "TrackingStatus"]
