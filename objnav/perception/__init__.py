"""Perception: detectors that turn camera frames into COCO-class detections.

Every detector satisfies the ``Detector`` protocol and is listed in ``DETECTORS``.
"""

from objnav.perception.detector import CameraFrame, Detector, DetectorKind
from objnav.perception.oracle import OracleConfig, OracleDetector

# The detectors objnav knows, by kind (learned detectors join with the import issue).
DETECTORS: dict[DetectorKind, type] = {
    DetectorKind.ORACLE: OracleDetector,
}

__all__ = ["DETECTORS", "CameraFrame", "Detector", "DetectorKind", "OracleConfig",
           "OracleDetector"]
