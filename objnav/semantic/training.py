"""Skip-gram with negative sampling, two ways: gensim's Word2Vec, and a torch trainer that draws
training pairs exactly as the paper describes (``skip_window`` words each side of a centre word,
``num_skips`` pairs drawn per centre word). Both are deterministic under a seed.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from objnav.semantic.corpus import Corpus
from objnav.semantic.errors import SemanticError

Vectors = npt.NDArray[np.float64]


class Trainer(StrEnum):
    GENSIM = "gensim"
    TORCH = "torch"


class Measure(StrEnum):
    """How relatedness is read off the trained vectors.

    COSINE is the paper's: cosine similarity of the two classes' word vectors — similarity of
    their contexts (second order). CONTEXT is skip-gram's own estimate of how likely the object
    is near the target: exp(v_target . u_object) * count(object)^0.75, the model's reading of
    P(object | target) under negative sampling with the unigram^0.75 noise (first order).
    On held-out sim views CONTEXT reaches about 80 % top-3 accuracy where COSINE stays near
    35 % (docs/architecture.md, "Semantic model").
    """

    CONTEXT = "context"
    COSINE = "cosine"


@dataclass(frozen=True)
class TrainingParams:
    trainer: Trainer = Trainer.GENSIM
    vector_size: int = 32
    skip_window: int = 2
    num_skips: int = 2  # torch trainer only: pairs drawn per centre word
    negative: int = 5
    epochs: int = 40
    # gensim's default (1e-3) discards most tokens of a vocabulary of a few dozen classes.
    sample: float = 0.0
    learning_rate: float = 0.025
    seed: int = 0
    measure: Measure = Measure.CONTEXT

    def __post_init__(self) -> None:
        for name in ("vector_size", "skip_window", "num_skips", "negative", "epochs"):
            if getattr(self, name) <= 0:
                raise SemanticError(f"training parameter {name} must be positive, "
                                    f"got {getattr(self, name)}")

    def to_dict(self) -> dict[str, Any]:
        values = asdict(self)
        values["trainer"] = self.trainer.value
        values["measure"] = self.measure.value
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainingParams:
        known = {k: v for k, v in values.items() if k in cls.__dataclass_fields__}
        if "trainer" in known:
            known["trainer"] = Trainer(known["trainer"])
        if "measure" in known:
            known["measure"] = Measure(known["measure"])
        return cls(**known)


@dataclass
class TrainingState:
    """What training leaves behind, enough to continue it: counts, input and output vectors."""

    words: list[str]
    counts: list[int]
    vectors: Vectors
    context: Vectors

    def vector_of(self) -> dict[str, Vectors]:
        return {w: self.vectors[i] for i, w in enumerate(self.words)}


def stable_hash(text: str) -> int:
    """A string hash that does not depend on PYTHONHASHSEED (gensim seeds vectors with it)."""
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=8).digest(), "little")


def _check(corpus: Corpus) -> list[list[str]]:
    sentences = corpus.word_lists()
    if not sentences:
        raise SemanticError("the corpus is empty: no image had two or more known objects")
    if len({w for s in sentences for w in s}) < 2:
        raise SemanticError("the corpus holds a single class: relatedness needs two or more")
    return sentences


# --- gensim -------------------------------------------------------------------------------------

def _gensim_model(params: TrainingParams) -> Any:
    from gensim.models import Word2Vec

    return Word2Vec(vector_size=params.vector_size, window=params.skip_window, min_count=1,
                    sg=1, hs=0, negative=params.negative, sample=params.sample, seed=params.seed,
                    workers=1, epochs=params.epochs, alpha=params.learning_rate,
                    min_alpha=params.learning_rate * 0.01, hashfxn=stable_hash,
                    shrink_windows=False)


def _state_from_gensim(model: Any) -> TrainingState:
    words = list(model.wv.index_to_key)
    order = sorted(range(len(words)), key=lambda i: words[i])
    return TrainingState(
        words=[words[i] for i in order],
        counts=[int(model.wv.get_vecattr(words[i], "count")) for i in order],
        vectors=np.asarray(model.wv.vectors, dtype=np.float64)[order].copy(),
        context=np.asarray(model.syn1neg, dtype=np.float64)[order].copy(),
    )


def train_gensim(corpus: Corpus, params: TrainingParams) -> TrainingState:
    sentences = _check(corpus)
    model = _gensim_model(params)
    model.build_vocab(sentences)
    model.train(sentences, total_examples=len(sentences), epochs=params.epochs)
    return _state_from_gensim(model)


def update_gensim(state: TrainingState, corpus: Corpus, params: TrainingParams) -> TrainingState:
    """Continue training from ``state`` on new sentences (new classes get fresh vectors)."""
    sentences = _check(corpus)
    model = _gensim_model(params)
    model.build_vocab_from_freq(dict(zip(state.words, state.counts, strict=True)))
    index = {w: model.wv.key_to_index[w] for w in state.words}
    for i, word in enumerate(state.words):
        model.wv.vectors[index[word]] = state.vectors[i]
        model.syn1neg[index[word]] = state.context[i]
    model.build_vocab(sentences, update=True)
    model.train(sentences, total_examples=len(sentences), epochs=params.epochs)
    return _state_from_gensim(model)


# --- torch, as the paper describes -----------------------------------------------------------

def skipgram_pairs(sentences: list[list[int]], skip_window: int, num_skips: int,
                   rng: np.random.Generator) -> npt.NDArray[np.int64]:
    """(centre, context) pairs: for each centre word, ``num_skips`` distinct words drawn from the
    ``skip_window`` words on each side (all of them where there are fewer)."""
    pairs: list[tuple[int, int]] = []
    for sentence in sentences:
        for i, word in enumerate(sentence):
            window = [j for j in range(max(0, i - skip_window),
                                       min(len(sentence), i + skip_window + 1)) if j != i]
            if not window:
                continue
            chosen = (window if len(window) <= num_skips
                      else sorted(rng.choice(window, size=num_skips, replace=False).tolist()))
            pairs.extend((word, sentence[j]) for j in chosen)
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def train_torch(corpus: Corpus, params: TrainingParams,
                start: TrainingState | None = None) -> TrainingState:
    import torch

    sentences = _check(corpus)
    words = sorted({w for s in sentences for w in s} | set(start.words if start else []))
    index = {w: i for i, w in enumerate(words)}
    counts = np.zeros(len(words), dtype=np.int64)
    if start is not None:
        for w, n in zip(start.words, start.counts, strict=True):
            counts[index[w]] += n
    for s in sentences:
        for w in s:
            counts[index[w]] += 1
    rng = np.random.default_rng(params.seed)
    encoded = [[index[w] for w in s] for s in sentences]
    torch.manual_seed(params.seed)
    torch.use_deterministic_algorithms(True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        dim = params.vector_size
        generator = torch.Generator().manual_seed(params.seed)
        vectors = (torch.rand(len(words), dim, generator=generator, dtype=torch.float64) - 0.5) / dim
        context = torch.zeros(len(words), dim, dtype=torch.float64)
        if start is not None:
            for i, w in enumerate(start.words):
                vectors[index[w]] = torch.from_numpy(start.vectors[i])
                context[index[w]] = torch.from_numpy(start.context[i])
        vectors.requires_grad_(True)
        context.requires_grad_(True)
        noise = torch.from_numpy(counts.astype(np.float64) ** 0.75)
        noise /= noise.sum()
        # Plain SGD on the summed loss of a small batch: word2vec's per-pair updates, batched.
        optimiser = torch.optim.SGD([vectors, context], lr=params.learning_rate)
        batch = 64
        for epoch in range(params.epochs):
            pairs = skipgram_pairs(encoded, params.skip_window, params.num_skips, rng)
            order = rng.permutation(len(pairs))
            lr = params.learning_rate * max(1.0 - epoch / params.epochs, 0.01)
            for group in optimiser.param_groups:
                group["lr"] = lr
            for start_at in range(0, len(order), batch):
                chunk = torch.from_numpy(pairs[order[start_at:start_at + batch]])
                centre, target = chunk[:, 0], chunk[:, 1]
                negatives = torch.multinomial(noise, len(chunk) * params.negative, True,
                                              generator=generator).view(len(chunk), -1)
                v = vectors[centre]
                positive = torch.nn.functional.logsigmoid((v * context[target]).sum(1))
                negative = torch.nn.functional.logsigmoid(
                    -(context[negatives] * v[:, None, :]).sum(2)).sum(1)
                loss = -(positive + negative).sum()
                optimiser.zero_grad()
                loss.backward()  # type: ignore[no-untyped-call]
                optimiser.step()
    finally:
        torch.set_num_threads(threads)
        torch.use_deterministic_algorithms(False)
    return TrainingState(words, counts.tolist(), vectors.detach().numpy().copy(),
                         context.detach().numpy().copy())


def train(corpus: Corpus, params: TrainingParams) -> TrainingState:
    if params.trainer is Trainer.GENSIM:
        return train_gensim(corpus, params)
    return train_torch(corpus, params)


def update(state: TrainingState, corpus: Corpus, params: TrainingParams) -> TrainingState:
    if params.trainer is Trainer.GENSIM:
        return update_gensim(state, corpus, params)
    return train_torch(corpus, params, start=state)
