"""Perception: detectors that turn camera frames into COCO-class detections."""

from objnav.perception.detector import CameraFrame, Detector, DetectorKind
from objnav.perception.oracle import OracleConfig, OracleDetector

__all__ = ["CameraFrame", "Detector", "DetectorKind", "OracleConfig", "OracleDetector"]
