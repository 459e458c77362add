"""The models the paper publishes (Figures 6 and 8), shipped in datasets/models, and model
lookup by name or path."""

from __future__ import annotations

from pathlib import Path

from objnav.paths import datasets_dir
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel

MODELS_FOLDER = "models"


def resolve_model(name_or_path: str) -> Path:
    candidate = Path(name_or_path)
    if candidate.suffix == ".json" or candidate.exists():
        return candidate
    named = datasets_dir() / MODELS_FOLDER / f"{name_or_path}.json"
    if not named.exists():
        known = sorted(p.stem for p in (datasets_dir() / MODELS_FOLDER).glob("*.json"))
        raise SemanticError(f"{name_or_path}: no such model (known: {', '.join(known)}; or "
                            "give a path)")
    return named


def load_model(name_or_path: str) -> SemanticModel:
    """``paper-office``, ``paper-kitchen``, ``default``, or a model file."""
    return SemanticModel.load(resolve_model(name_or_path))
