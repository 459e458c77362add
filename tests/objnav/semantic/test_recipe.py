"""The rules by which objnav sizes a corpus and its training, as the command line applies them."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.perception import LEARNED, LEARNED_DETECTORS, DetectorKind, LearnedOptions, build_detector
from objnav.perception.errors import PerceptionError
from objnav.semantic.corpus import Corpus, Sentence
from objnav.semantic.recipe import AUTO_EPOCH_WORDS, MIN_AUTO_EPOCHS, auto_epochs, default_min_count


def test_small_photo_sets_keep_classes_seen_in_one_percent_of_the_images() -> None:
    assert default_min_count(3000) == 300  # the paper's floor, for large sets
    assert default_min_count(2999) == 29
    assert default_min_count(100) == 2  # never below two sightings
    assert default_min_count(0) == 2


def _corpus(words: int) -> Corpus:
    return Corpus([Sentence(("cup",) * words, "test", "0")])


def test_training_aims_at_a_fixed_number_of_words_within_its_epoch_limits() -> None:
    assert auto_epochs(_corpus(10), maximum=50) == 50  # tiny: as many passes as allowed
    assert auto_epochs(_corpus(AUTO_EPOCH_WORDS // 8), maximum=50) == 8
    assert auto_epochs(_corpus(AUTO_EPOCH_WORDS), maximum=50) == MIN_AUTO_EPOCHS
    assert auto_epochs(Corpus(), maximum=50) == 50


def test_the_learned_detector_table_builds_every_learned_kind_and_no_other() -> None:
    assert set(LEARNED) == set(LEARNED_DETECTORS) == {DetectorKind.TORCHSCRIPT, DetectorKind.MASKRCNN}
    with pytest.raises(PerceptionError, match="needs the simulator's instance masks"):
        build_detector(DetectorKind.ORACLE, LearnedOptions(weights=Path("unused.pt")))
