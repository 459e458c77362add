"""What every detector is: a function of one camera frame."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from objnav.detector_kinds import DetectorKind
from objnav.messages.convert import Detection, Intrinsics


@dataclass(frozen=True)
class CameraFrame:
    stamp_ns: int
    intrinsics: Intrinsics
    rgb: npt.NDArray[np.uint8]
    depth_mm: npt.NDArray[np.uint16]
    instances: npt.NDArray[np.uint16] | None = None  # simulation only


class Detector(Protocol):
    """Detectors are deterministic given their construction (seed included) and frame order."""

    @property
    def kind(self) -> DetectorKind: ...

    @property
    def needs_instances(self) -> bool: ...

    def detect(self, frame: CameraFrame) -> list[Detection]: ...
