"""Paired differences between the variants of a benchmark run (--variant, --loops).

Every episode runs once per variant from the same start, so a variant's effect is best read off
the per-episode differences: their mean, with a 95 % confidence interval from Student's t over
the pairs, and how many episodes got better, stayed the same or got worse. Two trials a target
let one lucky start move a mean by more than a setting does; an interval that contains zero says
the difference is within what the starts alone give. The interval takes the starts as
independent draws, so it speaks for other starts in the same apartments, not for other
apartments: on three tuning apartments a rule came out beyond chance (+0.052 SPL, 36 pairs)
and lost on eight others (0.664 -> 0.641)."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from bench.navigation import TrialResult

# An episode's SPL within this of its pair's is the same (SPL is printed to three decimals).
SAME_SPL = 0.0005
CONFIDENCE = 0.95

EpisodeKey = tuple[str, str, str, int]  # strategy, scene, target, seed


@dataclass(frozen=True)
class Interval:
    """A mean difference and its confidence interval (nan bounds with fewer than two pairs)."""

    mean: float
    low: float
    high: float

    @classmethod
    def of(cls, differences: Sequence[float]) -> Interval:
        from scipy import stats  # not at import: every episode worker imports bench.navigation

        mean = statistics.fmean(differences)
        if len(differences) < 2:
            return cls(mean, math.nan, math.nan)
        spread = statistics.stdev(differences) / math.sqrt(len(differences))
        half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, len(differences) - 1)) * spread
        return cls(mean, mean - half, mean + half)

    @property
    def beyond_chance(self) -> bool:
        """Whether the interval leaves zero out."""
        return self.low > 0 or self.high < 0

    def text(self, digits: int) -> str:
        if math.isnan(self.low):
            return f"{self.mean:+.{digits}f}"
        return f"{self.mean:+.{digits}f} ({self.low:+.{digits}f} to {self.high:+.{digits}f})"

    def to_json(self) -> dict[str, float | None]:
        def num(v: float) -> float | None:
            return round(v, 4) if math.isfinite(v) else None

        return {"mean": num(self.mean), "low": num(self.low), "high": num(self.high)}


@dataclass(frozen=True)
class PairedDifference:
    """``other`` minus ``first`` for one strategy, over the episodes run under both."""

    strategy: str
    first: str
    other: str
    pairs: int
    spl: Interval
    time_s: Interval
    better: int  # episodes whose SPL rose under ``other``
    same: int
    worse: int
    success_first: int
    success_other: int

    def line(self) -> str:
        verdict = ("beyond chance" if self.spl.beyond_chance
                   else "within chance" if not math.isnan(self.spl.low)
                   else "one pair: no interval")
        episodes = "episode" if self.pairs == 1 else "episodes"
        return (f"{self.other} against {self.first} for {self.strategy}, paired over "
                f"{self.pairs} {episodes}: SPL {self.spl.text(3)}, {verdict} "
                f"({CONFIDENCE:.0%} interval); {self.better} better, {self.same} the same, "
                f"{self.worse} worse; time {self.time_s.text(1)} s")

    def to_json(self) -> dict[str, object]:
        return {"strategy": self.strategy, "first": self.first, "other": self.other,
                "pairs": self.pairs, "spl": self.spl.to_json(), "time_s": self.time_s.to_json(),
                "spl_beyond_chance": self.spl.beyond_chance, "better": self.better,
                "same": self.same, "worse": self.worse,
                "successes": {"first": self.success_first, "other": self.success_other}}


def _key(result: TrialResult) -> EpisodeKey:
    t = result.trial
    return (t.strategy, t.scene_label, t.target, t.seed)


def paired_differences(results: Sequence[TrialResult]) -> list[PairedDifference]:
    """Per strategy (in the order first run) and each variant after the first (in the
    benchmark's order): the differences over the episodes both ran."""
    variants = list(dict.fromkeys(r.trial.variant for r in results))
    if len(variants) < 2:
        return []
    by_variant: dict[str, dict[EpisodeKey, TrialResult]] = {name: {} for name in variants}
    for r in results:
        by_variant[r.trial.variant][_key(r)] = r
    first, out = variants[0], []
    strategies = list(dict.fromkeys(r.trial.strategy for r in results))
    for strategy in strategies:
        for other in variants[1:]:
            keys = [k for k in by_variant[first] if k[0] == strategy and k in by_variant[other]]
            if not keys:
                continue
            a = [by_variant[first][k] for k in keys]
            b = [by_variant[other][k] for k in keys]
            spl = [y.spl - x.spl for x, y in zip(a, b, strict=True)]
            out.append(PairedDifference(
                strategy, first, other, len(keys), Interval.of(spl),
                Interval.of([y.time_s - x.time_s for x, y in zip(a, b, strict=True)]),
                sum(d > SAME_SPL for d in spl), sum(abs(d) <= SAME_SPL for d in spl),
                sum(d < -SAME_SPL for d in spl),
                sum(x.success for x in a), sum(y.success for y in b)))
    return out


def paired_table(differences: Sequence[PairedDifference]) -> str:
    """The differences as a markdown table."""
    lines = [f"| strategy | variant against {differences[0].first} | episodes | success "
             f"| SPL difference ({CONFIDENCE:.0%} interval) | better / same / worse "
             f"| time difference (s, {CONFIDENCE:.0%} interval) |",
             "|---|---|---|---|---|---|---|"]
    for d in differences:
        lines.append(f"| {d.strategy} | {d.other} | {d.pairs} | {d.success_first} → "
                     f"{d.success_other} | {d.spl.text(3)} | {d.better} / {d.same} / {d.worse} "
                     f"| {d.time_s.text(1)} |")
    return "\n".join(lines)
