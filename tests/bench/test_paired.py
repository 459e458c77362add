"""Paired differences between variants: per-episode pairs by scene, target and seed, the mean
with its t interval, the better / same / worse counts, the table, the line and the JSON."""

from __future__ import annotations

import json
import math

import pytest
from scipy import stats

from bench.navigation import Trial, TrialResult
from bench.paired import Interval, paired_differences, paired_table


def result(variant: str, seed: int, spl: float, *, scene: str = "apartment",
           strategy: str = "semantic-frontier", time_s: float = 60.0) -> TrialResult:
    trial = Trial(strategy, "cup", seed, f"runs/{variant}/{seed}.mcap", 300.0,
                  scene_label=scene, variant=variant)
    return TrialResult(trial, spl > 0, time_s, 10.0, spl, spl)


def test_the_interval_is_students_t_over_the_pairs() -> None:
    differences = [0.1, 0.0, 0.2, -0.1, 0.05]
    interval = Interval.of(differences)
    mean = sum(differences) / 5
    sd = math.sqrt(sum((d - mean) ** 2 for d in differences) / 4)
    half = stats.t.ppf(0.975, 4) * sd / math.sqrt(5)
    assert interval.mean == pytest.approx(mean)
    assert interval.low == pytest.approx(mean - half) and interval.high == pytest.approx(mean + half)
    assert not interval.beyond_chance  # zero inside
    assert Interval.of([0.1, 0.12, 0.09, 0.11]).beyond_chance
    assert Interval.of([-0.1, -0.12, -0.09]).beyond_chance
    one = Interval.of([0.3])
    assert math.isnan(one.low) and one.text(3) == "+0.300"
    assert one.to_json() == {"mean": 0.3, "low": None, "high": None}


def test_episodes_pair_by_scene_target_and_seed_in_any_order() -> None:
    results = [
        result("off", 0, 0.5), result("off", 1, 0.6), result("off", 0, 0.4, scene="g1"),
        # The other variant's rows in another order, one episode missing from it.
        result("on", 1, 0.6, time_s=50.0), result("on", 0, 0.8, scene="g1", time_s=40.0),
    ]
    [d] = paired_differences(results)
    assert (d.first, d.other, d.pairs) == ("off", "on", 2)
    assert d.spl.mean == pytest.approx((0.0 + 0.4) / 2)
    assert d.time_s.mean == pytest.approx((-10.0 - 20.0) / 2)
    assert (d.better, d.same, d.worse) == (1, 1, 0)
    assert (d.success_first, d.success_other) == (2, 2)


def test_the_table_the_line_and_the_json() -> None:
    results = ([result("off", seed, 0.5) for seed in range(4)]
               + [result("on", seed, 0.6 + 0.01 * seed, time_s=50.0) for seed in range(4)]
               + [result("worse", seed, 0.2 if seed else 0.0) for seed in range(4)])
    on, worse = paired_differences(results)
    assert on.line().startswith("on against off for semantic-frontier, paired over 4 episodes: "
                                "SPL +0.115 (+0.094 to +0.136), beyond chance (95% interval); "
                                "4 better, 0 the same, 0 worse; time -10.0")
    assert worse.spl.mean == pytest.approx(-0.35) and worse.success_other == 3
    lines = paired_table([on, worse]).splitlines()
    assert lines[0].startswith("| strategy | variant against off | episodes | success | SPL "
                               "difference (95% interval) |")
    assert lines[2].startswith("| semantic-frontier | on | 4 | 4 → 4 | +0.115 (+0.094 to +0.136) "
                               "| 4 / 0 / 0 |")
    assert lines[3].startswith("| semantic-frontier | worse | 4 | 4 → 3 |")
    document = json.loads(json.dumps(on.to_json()))
    assert document["spl_beyond_chance"] is True and document["pairs"] == 4
    assert document["spl"]["mean"] == pytest.approx(0.115)


def test_no_variants_no_differences() -> None:
    assert paired_differences([result("", 0, 0.5), result("", 1, 0.7)]) == []
    # A strategy run under one variant only has nothing to pair.
    assert paired_differences([result("off", 0, 0.5), result("on", 0, 0.5, strategy="oracle")]) == []
