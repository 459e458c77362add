from __future__ import annotations

import numpy as np
import pytest

from objnav.semantic.corpus import Corpus
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel, association_matrix
from objnav.semantic.training import (
    Measure,
    Trainer,
    TrainingParams,
    skipgram_pairs,
    train,
    update,
)
from tests.objnav.semantic.fixtures import KITCHEN, OFFICE, synthetic_corpus


def test_pairs_follow_skip_window_and_num_skips() -> None:
    rng = np.random.default_rng(0)
    all_pairs = skipgram_pairs([[0, 1, 2, 3]], skip_window=2, num_skips=4, rng=rng)
    assert sorted(map(tuple, all_pairs.tolist())) == sorted(
        [(0, 1), (0, 2), (1, 0), (1, 2), (1, 3), (2, 0), (2, 1), (2, 3), (3, 1), (3, 2)])
    drawn = skipgram_pairs([[0, 1, 2, 3, 4]], skip_window=2, num_skips=2, rng=rng)
    centres = drawn[:, 0].tolist()
    assert centres == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]  # num_skips pairs per centre word
    assert all(abs(int(c) - int(o)) <= 2 and c != o for c, o in drawn.tolist())


@pytest.mark.parametrize("trainer", list(Trainer))
def test_same_seed_same_matrix_bytes(trainer: Trainer) -> None:
    corpus = synthetic_corpus(60)
    params = TrainingParams(trainer=trainer, epochs=8, seed=3)
    a, b = train(corpus, params), train(corpus, params)
    assert association_matrix(a.vectors).tobytes() == association_matrix(b.vectors).tobytes()
    other = train(corpus, TrainingParams(trainer=trainer, epochs=8, seed=4))
    assert association_matrix(other.vectors).tobytes() != association_matrix(a.vectors).tobytes()


@pytest.mark.parametrize("measure", list(Measure))
@pytest.mark.parametrize("trainer", list(Trainer))
def test_learned_relatedness_follows_cooccurrence(trainer: Trainer, measure: Measure) -> None:
    params = TrainingParams(trainer=trainer, epochs=30, measure=measure)
    state = train(synthetic_corpus(), params)
    model = SemanticModel.from_state("m", state, params, {}, [])
    assert model.training["measure"] == measure.value
    for target, same, other in (("keyboard", OFFICE, KITCHEN), ("cup", KITCHEN, OFFICE)):
        top = model.top(target, 3)
        assert all(name in same for name in top), (target, top)
        assert max(model.relatedness(target, o) for o in other) < min(
            model.relatedness(target, s) for s in top)


def test_rows_are_normalised() -> None:
    from objnav.semantic.model import context_matrix

    state = train(synthetic_corpus(40), TrainingParams(epochs=5))
    for matrix in (association_matrix(state.vectors), context_matrix(state)):
        assert np.all(np.isnan(np.diag(matrix)))
        assert np.allclose(np.nanmax(matrix, axis=1), 1.0)
        assert np.nanmin(matrix) >= 0.0
    # The paper's measure is the cosine of the two class vectors, scaled per row.
    v = state.vectors / np.linalg.norm(state.vectors, axis=1, keepdims=True)
    row = np.clip(v[0] @ v.T, 0, None)
    row[0] = np.nan
    assert np.allclose(association_matrix(state.vectors)[0], row / np.nanmax(row), equal_nan=True)


def test_incremental_update_adds_a_class() -> None:
    base = synthetic_corpus(60)
    params = TrainingParams(epochs=10)
    state = train(base, params)
    from objnav.semantic.corpus import ImageObjects

    boxes = [(0.0, 0.0, 1.0, 1.0), (2.0, 0.0, 3.0, 1.0), (5.0, 0.0, 6.0, 1.0)]
    new = Corpus.from_images([ImageObjects("new", str(i), tuple(zip(
        ["teddy bear", "book", "keyboard"], boxes, strict=True))) for i in range(30)])
    updated = update(state, new, params)
    assert "teddy bear" in updated.words and set(state.words) <= set(updated.words)
    again = update(state, new, params)
    assert np.array_equal(updated.vectors, again.vectors)
    # Known words keep their trained vectors as the starting point, so they stay close.
    i_old, i_new = state.words.index("cup"), updated.words.index("cup")
    cosine = np.dot(state.vectors[i_old], updated.vectors[i_new]) / (
        np.linalg.norm(state.vectors[i_old]) * np.linalg.norm(updated.vectors[i_new]))
    assert cosine > 0.5


def test_bad_corpora() -> None:
    with pytest.raises(SemanticError, match="empty"):
        train(Corpus(), TrainingParams())
    from objnav.semantic.corpus import ImageObjects

    one = Corpus.from_images([ImageObjects("s", "1", (("cup", (0, 0, 1, 1)), ("cup", (2, 2, 3, 3))))])
    with pytest.raises(SemanticError, match="single class"):
        train(one, TrainingParams())
    with pytest.raises(SemanticError, match="epochs must be positive"):
        TrainingParams(epochs=0)
