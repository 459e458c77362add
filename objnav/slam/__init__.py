"""RGB-D SLAM front end: ORB visual odometry with keyframes, wheel odometry as prior and fallback."""

from objnav.slam.errors import SlamError
from objnav.slam.odometry import Keyframe, RgbdOdometry, SlamConfig, TrackingStatus, TrackResult

__all__ = ["Keyframe", "RgbdOdometry", "SlamConfig", "SlamError", "TrackResult", "TrackingStatus"]
