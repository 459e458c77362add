"""Search strategies: the decision node and its baselines, listed in one table."""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum

import numpy as np

from objnav.policy.base import Action, Observation, Policy, PolicyConfig
from objnav.policy.random_search import RandomSearch


class Strategy(StrEnum):
    RANDOM = "random"


POLICIES: dict[Strategy, Callable[[PolicyConfig, np.random.Generator], Policy]] = {
    Strategy.RANDOM: RandomSearch,
}


def make_policy(strategy: Strategy, config: PolicyConfig, rng: np.random.Generator) -> Policy:
    return POLICIES[strategy](config, rng)


__all__ = ["POLICIES", "Action", "Observation", "Policy", "PolicyConfig", "Strategy",
           "make_policy"]
