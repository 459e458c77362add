"""Search strategies: the decision node and its baselines, listed in one table."""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum

import numpy as np

from objnav.policy.base import Action, Observation, Policy, PolicyConfig
from objnav.policy.random_search import RandomSearch
from objnav.policy.semantic_search import SemanticSearch


class Strategy(StrEnum):
    RANDOM = "random"
    SEMANTIC = "semantic"


POLICIES: dict[Strategy, Callable[[PolicyConfig, np.random.Generator], Policy]] = {
    Strategy.RANDOM: RandomSearch,
    Strategy.SEMANTIC: SemanticSearch,
}

# Strategies that read the semantic model.
USES_MODEL = frozenset({Strategy.SEMANTIC})


def make_policy(strategy: Strategy, config: PolicyConfig, rng: np.random.Generator) -> Policy:
    return POLICIES[strategy](config, rng)


__all__ = ["POLICIES", "USES_MODEL", "Action", "Observation", "Policy", "PolicyConfig", "Strategy",
           "make_policy"]
