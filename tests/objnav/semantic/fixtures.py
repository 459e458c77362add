"""A small corpus with clear structure: office things together, kitchen things together."""

from __future__ import annotations

import numpy as np

from objnav.semantic.corpus import Corpus, ImageObjects

OFFICE = ["keyboard", "mouse", "laptop", "tv", "book"]
KITCHEN = ["bowl", "cup", "sink", "bottle", "oven"]


def synthetic_images(count: int = 120, seed: int = 0,
                     groups: tuple[list[str], ...] = (OFFICE, KITCHEN)) -> list[ImageObjects]:
    rng = np.random.default_rng(seed)
    images = []
    for k in range(count):
        group = groups[k % len(groups)]
        chosen = rng.choice(len(group), size=int(rng.integers(3, len(group) + 1)), replace=False)
        base = rng.uniform(0, 400, size=2)
        objects = []
        for rank, i in enumerate(chosen):
            x, y = base + rng.normal(0, 20 + 10 * rank, size=2)
            objects.append((group[int(i)], (x - 10, y - 10, x + 10, y + 10)))
        images.append(ImageObjects("synthetic", str(k), tuple(objects)))
    return images


def synthetic_corpus(count: int = 120, seed: int = 0) -> Corpus:
    return Corpus.from_images(synthetic_images(count, seed))
