"""Perception: detectors that turn camera frames into COCO-class detections.

Every detector satisfies the ``Detector`` protocol and is listed in ``DETECTORS``. The learned
ones (TorchScript YOLO-style networks, Mask R-CNN) import torch only when built.
"""

from objnav.perception.detector import CameraFrame, Detector, DetectorKind
from objnav.perception.errors import PerceptionError
from objnav.perception.learned import LearnedDetector, LearnedOptions
from objnav.perception.maskrcnn import MaskRCNNConfig, MaskRCNNDetector
from objnav.perception.oracle import OracleConfig, OracleDetector
from objnav.perception.torchscript import TorchScriptConfig, TorchScriptDetector

# The detectors objnav knows, by kind.
DETECTORS: dict[DetectorKind, type] = {
    DetectorKind.ORACLE: OracleDetector,
    DetectorKind.TORCHSCRIPT: TorchScriptDetector,
    DetectorKind.MASKRCNN: MaskRCNNDetector,
}

# The kinds that run on any colour image (the oracle reads the simulator's instance masks).
LEARNED_DETECTORS: tuple[DetectorKind, ...] = tuple(
    kind for kind, cls in DETECTORS.items() if hasattr(cls, "from_options"))


def build_detector(kind: DetectorKind, options: LearnedOptions) -> LearnedDetector:
    """The learned detector ``kind``, built from local weights."""
    factory = getattr(DETECTORS[kind], "from_options", None)
    if factory is None:
        raise PerceptionError(f"the {kind.value} detector needs the simulator's instance masks; "
                              "learned detectors: "
                              f"{', '.join(k.value for k in LEARNED_DETECTORS)}")
    detector: LearnedDetector = factory(options)
    return detector


__all__ = ["DETECTORS", "LEARNED_DETECTORS", "CameraFrame", "Detector", "DetectorKind",
           "LearnedDetector", "LearnedOptions", "MaskRCNNConfig", "MaskRCNNDetector", "OracleConfig",
           "OracleDetector", "TorchScriptConfig", "TorchScriptDetector", "build_detector"]
