"""Procedural textures, so that walls, floors and furniture give feature-based SLAM corners.

Each texture is drawn from a fixed seed of its own, so every run renders the same pixels.
"""

from __future__ import annotations

import tempfile
import zlib
from functools import cache
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

SIZE = 256
Image = npt.NDArray[np.uint8]


def _rng(name: str) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(name.encode()))


def _noise(rng: np.random.Generator, scale: int, amplitude: float) -> npt.NDArray[np.float64]:
    coarse = rng.normal(0, 1, (SIZE // scale + 1, SIZE // scale + 1))
    field = cv2.resize(coarse, (SIZE, SIZE), interpolation=cv2.INTER_CUBIC)
    return np.asarray(field, dtype=np.float64) * amplitude


def _base(colour: tuple[int, int, int]) -> npt.NDArray[np.float64]:
    base: npt.NDArray[np.float64] = np.ones((SIZE, SIZE, 3)) * np.array(colour, dtype=np.float64)
    return base


def _to_image(values: npt.NDArray[np.float64]) -> Image:
    image: Image = np.clip(values, 0, 255).astype(np.uint8)
    return image


def wood(rng: np.random.Generator) -> Image:
    y = np.arange(SIZE)[:, None] * np.ones((1, SIZE))
    grain = 18 * np.sin(y / 3.0 + _noise(rng, 32, 4.0)) + _noise(rng, 8, 10)
    image = _base((150, 105, 65)) + grain[:, :, None] * np.array([1.0, 0.8, 0.5])
    for row in range(0, SIZE, 42):  # plank joints
        image[row:row + 2] *= 0.5
    return _to_image(image)


def tiles(rng: np.random.Generator) -> Image:
    image = _base((205, 205, 195)) + _noise(rng, 16, 12)[:, :, None]
    tints = rng.uniform(-25, 25, (8, 8))
    for i in range(8):
        for j in range(8):
            image[i * 32:(i + 1) * 32, j * 32:(j + 1) * 32] += tints[i, j]
    image[::32] = 90
    image[:, ::32] = 90
    return _to_image(image)


def carpet(rng: np.random.Generator) -> Image:
    image = _base((120, 80, 90)) + _noise(rng, 4, 18)[:, :, None] + _noise(rng, 32, 20)[:, :, None]
    return _to_image(image)


def plaster(rng: np.random.Generator) -> Image:
    # Speckle at the scale of a few pixels gives ORB corners even on a bare wall seen up close.
    image = (_base((225, 220, 205)) + _noise(rng, 2, 22)[:, :, None] + _noise(rng, 8, 12)[:, :, None]
             + _noise(rng, 64, 14)[:, :, None])
    for _ in range(40):  # pictures, switches, stains: blobs with corners
        x, y = rng.integers(0, SIZE - 40, size=2)
        w, h = rng.integers(8, 40, size=2)
        image[y:y + h, x:x + w] = rng.uniform(40, 200, size=3)
        image[y:y + h, x:x + 2] = 30
    return _to_image(image)


def marble(rng: np.random.Generator) -> Image:
    veins = np.abs(np.sin(_noise(rng, 32, 6.0) + np.arange(SIZE)[None, :] / 20.0))
    image = _base((230, 228, 222)) - 80 * (veins < 0.12)[:, :, None] + _noise(rng, 4, 6)[:, :, None]
    return _to_image(image)


def metal(rng: np.random.Generator) -> Image:
    x = np.arange(SIZE)[None, :] * np.ones((SIZE, 1))
    image = _base((175, 178, 182)) + (12 * np.sin(x / 1.5) + _noise(rng, 4, 6))[:, :, None]
    image[SIZE // 3:SIZE // 3 + 3] = 60  # a handle line
    return _to_image(image)


def fabric(rng: np.random.Generator) -> Image:
    x = np.arange(SIZE)[None, :] * np.ones((SIZE, 1))
    y = x.T
    weave = 14 * np.sign(np.sin(x / 2.0) * np.sin(y / 2.0))
    image = _base((200, 190, 215)) + (weave + _noise(rng, 16, 15))[:, :, None]
    for row in range(0, SIZE, 64):
        image[row:row + 6] -= 60
    return _to_image(image)


PAINTERS = {"wood": wood, "tiles": tiles, "carpet": carpet, "plaster": plaster,
            "marble": marble, "metal": metal, "fabric": fabric}


def texture_image(name: str) -> Image:
    """The RGB texture called ``name`` (an unknown name gets the plaster pattern)."""
    painter = PAINTERS.get(name, plaster)
    image: Image = painter(_rng(name))
    return image


@cache
def _folder() -> Path:
    return Path(tempfile.mkdtemp(prefix="objnav-textures-"))


def texture_file(name: str) -> Path:
    """A PNG of the texture, for PyBullet's loadTexture (written once per process)."""
    path = _folder() / f"{name}.png"
    if not path.exists():
        cv2.imwrite(str(path), cv2.cvtColor(texture_image(name), cv2.COLOR_RGB2BGR))
    return path
