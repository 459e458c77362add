"""Perception: detectors that turn camera frames into COCO-class detections.

Every detector satisfies the ``Detector`` protocol and is listed in ``DETECTORS``. The learned
ones (TorchScript YOLO-style networks, Mask R-CNN) import torch only when built.
"""

from collections.abc import Callable

from objnav.detector_kinds import LEARNED_DETECTORS, DetectorKind
from objnav.perception.detector import CameraFrame, Detector
from objnav.perception.errors import PerceptionError
from objnav.perception.learned import LearnedDetector, LearnedOptions
from objnav.perception.maskrcnn import MaskRCNNConfig, MaskRCNNDetector
from objnav.perception.oracle import OracleConfig, OracleDetector
from objnav.perception.torchscript import TorchScriptConfig, TorchScriptDetector

# The detectors that run on any colour image, by kind: each builds itself from local weights.
LEARNED: dict[DetectorKind, Callable[[LearnedOptions], LearnedDetector]] = {
    DetectorKind.TORCHSCRIPT: TorchScriptDetector.from_options,
    DetectorKind.MASKRCNN: MaskRCNNDetector.from_options,
}
# The detectors objnav knows, by kind (the oracle reads the simulator's instance masks).
DETECTORS: dict[DetectorKind, type[Detector]] = {
    DetectorKind.ORACLE: OracleDetector,
    DetectorKind.TORCHSCRIPT: TorchScriptDetector,
    DetectorKind.MASKRCNN: MaskRCNNDetector,
}


def build_detector(kind: DetectorKind, options: LearnedOptions) -> LearnedDetector:
    """The learned detector ``kind``, built from local weights."""
    factory = LEARNED.get(kind)
    if factory is None:
        raise PerceptionError(f"the {kind.value} detector needs the simulator's instance masks; "
                              "learned detectors: "
                              f"{', '.join(k.value for k in LEARNED_DETECTORS)}")
    return factory(options)


__all__ = ["DETECTORS", "LEARNED", "LEARNED_DETECTORS", "CameraFrame", "Detector", "DetectorKind",
           "LearnedDetector", "LearnedOptions", "MaskRCNNConfig", "MaskRCNNDetector", "OracleConfig",
           "OracleDetector", "TorchScriptConfig", "TorchScriptDetector", "build_detector"]
