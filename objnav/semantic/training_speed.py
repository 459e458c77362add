"""`objnav bench model`: skip-gram training throughput and incremental updates, measured in one
run on one core."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from objnav.semantic.corpus import Corpus, Sentence
from objnav.semantic.training import Trainer, TrainingParams, train, update

TARGET_TRAIN_S = 60.0
TARGET_UPDATE_S = 1.0
CLUSTERS = (
    ("keyboard", "mouse", "laptop", "tv", "book", "cup", "chair", "potted plant"),
    ("bowl", "cup", "sink", "bottle", "oven", "refrigerator", "wine glass", "dining table"),
    ("bed", "teddy bear", "clock", "book", "remote", "tv", "potted plant", "vase"),
    ("couch", "tv", "remote", "vase", "book", "potted plant", "clock", "cup"),
)


def synthetic_corpus(sentences: int, words: int = 8, seed: int = 0) -> Corpus:
    """Sentences of ``words`` words drawn from four overlapping room clusters."""
    rng = np.random.default_rng(seed)
    vocab = sorted({w for cluster in CLUSTERS for w in cluster})
    index = {w: i for i, w in enumerate(vocab)}
    table = np.array([[index[w] for w in cluster] for cluster in CLUSTERS])
    picks = rng.integers(0, table.shape[1], size=(sentences, words))
    rooms = rng.integers(0, len(CLUSTERS), size=sentences)
    tokens = table[rooms[:, None], picks]
    return Corpus([Sentence(tuple(vocab[t] for t in row), "bench", str(k))
                   for k, row in enumerate(tokens.tolist())])


@dataclass
class ModelBenchResult:
    sentences: int
    epochs: int
    gensim_train_s: float
    torch_sentences: int
    torch_train_s: float
    update_sentences: int
    update_s: float
    retrain_s: float

    @property
    def gensim_words_per_s(self) -> float:
        return self.sentences * 8 * self.epochs / self.gensim_train_s

    @property
    def torch_words_per_s(self) -> float:
        return self.torch_sentences * 8 * self.epochs / self.torch_train_s

    @property
    def targets_met(self) -> bool:
        return self.gensim_train_s <= TARGET_TRAIN_S and self.update_s <= TARGET_UPDATE_S

    def report(self) -> str:
        ok = {True: "ok", False: "MISSED"}
        return "\n".join([
            f"objnav bench model: sentences of 8 words, {self.epochs} epochs, one worker",
            "",
            "| trainer | sentences | seconds | words/s |",
            "|---|---|---|---|",
            f"| gensim | {self.sentences} | {self.gensim_train_s:.1f} | "
            f"{self.gensim_words_per_s:,.0f} |",
            f"| torch (paper pairs) | {self.torch_sentences} | {self.torch_train_s:.1f} | "
            f"{self.torch_words_per_s:,.0f} |",
            "",
            f"torch / gensim throughput: {self.torch_words_per_s / self.gensim_words_per_s:.3f}",
            f"incremental update of {self.update_sentences} sentences: {self.update_s:.3f} s; "
            f"full retrain on the union: {self.retrain_s:.1f} s (update / retrain "
            f"{self.update_s / self.retrain_s:.4f})",
            "",
            "targets:",
            f"  {self.sentences} sentences, {self.epochs} epochs with gensim <= "
            f"{TARGET_TRAIN_S:.0f} s: {self.gensim_train_s:.1f} s "
            f"{ok[self.gensim_train_s <= TARGET_TRAIN_S]}",
            f"  update of {self.update_sentences} sentences <= {TARGET_UPDATE_S:.0f} s: "
            f"{self.update_s:.3f} s {ok[self.update_s <= TARGET_UPDATE_S]}",
        ])


def run_model_bench(sentences: int = 1_000_000, epochs: int = 5, torch_sentences: int = 20_000,
                    update_sentences: int = 1_000, seed: int = 0) -> ModelBenchResult:
    corpus = synthetic_corpus(sentences, seed=seed)
    params = TrainingParams(trainer=Trainer.GENSIM, epochs=epochs, seed=seed)
    start = time.perf_counter()
    state = train(corpus, params)
    gensim_s = time.perf_counter() - start

    small = Corpus(corpus.sentences[:torch_sentences])
    start = time.perf_counter()
    train(small, TrainingParams(trainer=Trainer.TORCH, epochs=epochs, seed=seed))
    torch_s = time.perf_counter() - start

    new = synthetic_corpus(update_sentences, seed=seed + 1)
    start = time.perf_counter()
    update(state, new, params)
    update_s = time.perf_counter() - start
    start = time.perf_counter()
    train(corpus.extended(new), params)
    retrain_s = time.perf_counter() - start
    return ModelBenchResult(sentences, epochs, gensim_s, torch_sentences, torch_s,
                            update_sentences, update_s, retrain_s)
