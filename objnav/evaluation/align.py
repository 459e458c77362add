"""Umeyama alignment of an estimate onto the ground truth: SE(3), Sim(3) or none.

``gt ≈ s R est + t``, least squares over matched positions (Umeyama, IEEE PAMI 1991), computed
as evo's ``geometry.umeyama_alignment``. For SE(3) it is also what ``evaluate_ate.py``'s
``align()`` computes: its matrix ``W`` is ``n`` times Umeyama's covariance, and scaling a
matrix scales its singular values only, so rotation, reflection test and translation agree.

One difference is deliberate: evo refuses points whose covariance has rank below 2 (all on
one line, as a robot driving straight). The ATE of such points does not depend on the
rotation about that line, so objnav aligns them as ``evaluate_ate.py`` does and only refuses
a Sim(3) scale when the estimate's points are all one point.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from objnav.evaluation.errors import EvaluationError
from objnav.evaluation.trajectory import FloatArray


class AlignmentMethod(StrEnum):
    SE3 = "se3"  # rotation and translation (evaluate_ate.py, evo -a)
    SIM3 = "sim3"  # rotation, translation and scale (evo -as)
    NONE = "none"


@dataclass(frozen=True, eq=False)
class Alignment:
    """``x -> scale * rotation @ x + translation``, the estimate's frame to the ground truth's."""

    method: AlignmentMethod
    rotation: FloatArray  # (3, 3)
    translation: FloatArray  # (3,)
    scale: float

    @classmethod
    def identity(cls) -> Alignment:
        return cls(AlignmentMethod.NONE, np.eye(3), np.zeros(3), 1.0)

    def apply(self, positions: FloatArray) -> FloatArray:
        """(N, 3) positions mapped; scaled first, then rigidly moved, as evo does."""
        scaled = positions * self.scale if self.scale != 1.0 else positions
        return np.asarray(scaled @ self.rotation.T + self.translation, dtype=np.float64)

    def apply_poses(self, poses: FloatArray) -> FloatArray:
        """(N, 4, 4) poses mapped: positions as ``apply``, orientations rotated."""
        out = np.array(poses, dtype=np.float64, copy=True)
        out[:, :3, :3] = self.rotation @ poses[:, :3, :3]
        out[:, :3, 3] = self.apply(poses[:, :3, 3])
        return out

    def to_json(self) -> dict[str, Any]:
        return {"method": self.method.value, "rotation": self.rotation.tolist(),
                "translation": self.translation.tolist(), "scale": self.scale}


def umeyama(x: FloatArray, y: FloatArray, *, with_scale: bool,
            source: str = "") -> tuple[FloatArray, FloatArray, float]:
    """Rotation, translation and scale minimising ``sum |y_i - (s R x_i + t)|^2``.

    ``x`` and ``y`` are (m, n): one point per column.
    """
    if x.shape != y.shape or x.ndim != 2:
        raise EvaluationError(f"{source}: point sets of shapes {x.shape} and {y.shape}")
    m, n = x.shape
    mean_x = x.mean(axis=1)
    mean_y = y.mean(axis=1)
    sigma_x = 1.0 / n * (np.linalg.norm(x - mean_x[:, np.newaxis]) ** 2)
    cov_xy = (y - mean_y[:, np.newaxis]) @ (x - mean_x[:, np.newaxis]).T / n
    u, d, v = np.linalg.svd(cov_xy)
    s = np.eye(m)
    if np.linalg.det(u) * np.linalg.det(v) < 0.0:
        s[m - 1, m - 1] = -1  # a rotation, not a reflection
    r = u @ s @ v
    if with_scale:
        if not sigma_x > 0:
            raise EvaluationError(f"{source}: all {n} matched estimate positions are one "
                                  "point; no Sim(3) scale can be fitted")
        c = float(1.0 / sigma_x * np.trace(np.diag(d) @ s))
    else:
        c = 1.0
    t = mean_y - c * (r @ mean_x)
    return r, t, c


def align(est_positions: FloatArray, gt_positions: FloatArray, method: AlignmentMethod,
          source: str = "") -> Alignment:
    """The ``method`` alignment of matched (N, 3) estimate positions onto the ground truth's."""
    if method is AlignmentMethod.NONE:
        return Alignment.identity()
    r, t, c = umeyama(est_positions.T, gt_positions.T, with_scale=method is AlignmentMethod.SIM3,
                      source=source)
    return Alignment(method, r, t, c)
