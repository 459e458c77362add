"""How objnav makes its models, in numbers and rules the command line only passes on: the
recipe of the shipped default model, the class-count floor of a corpus read from photos, and
how many passes training makes over a corpus. Plain Python, so that ``--help`` can name them
without importing the trainer."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from objnav.semantic.corpus import Corpus

# The default model: views of generated apartments (seeds from 1000; the evaluation apartment
# is hand-made and never among them).
DEFAULT_SCENES = 40
DEFAULT_FIRST_SCENE = 1000
DEFAULT_VIEWS = 80
DEFAULT_MIN_COUNT = 20
# Held-out generated apartments (model eval --sim), apart from every training seed.
HELD_OUT_FIRST_SCENE = 2000
HELD_OUT_VIEWS = 60
HELD_OUT_SEED = 1
# Training aims at a fixed amount of work: about this many words, within these epochs.
AUTO_EPOCH_WORDS = 20_000_000
MIN_AUTO_EPOCHS = 5


def default_min_count(images: int) -> int:
    """The paper keeps classes seen more than 300 times in its large image sets; a fixed 300
    would empty a 100-photo collection, so small sets scale it down."""
    return 300 if images >= 3000 else max(2, images // 100)


def auto_epochs(corpus: Corpus, maximum: int) -> int:
    """Small corpora need many passes, large ones few: aim at a fixed amount of training."""
    words = sum(len(s.words) for s in corpus.sentences)
    return max(MIN_AUTO_EPOCHS, min(maximum, math.ceil(AUTO_EPOCH_WORDS / max(words, 1))))
