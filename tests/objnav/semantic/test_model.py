from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel, combine
from objnav.semantic.paper import load_model
from objnav.semantic.reliability import compare, reliability
from objnav.semantic.training import TrainingParams, train
from tests.objnav.semantic.fixtures import synthetic_corpus, synthetic_images


def test_paper_models_load_by_name() -> None:
    office = load_model("paper-office")
    assert office.relatedness("mouse", "laptop") == 1.0
    assert office.relatedness("cup", "book") == 1.0
    assert office.relatedness("laptop", "cup") == pytest.approx(0.057)
    assert office.top("mouse") == ["laptop", "keyboard", "book"]
    kitchen = load_model("paper-kitchen")
    assert kitchen.place_type == "kitchen" and kitchen.relatedness("sink", "refrigerator") == 1.0
    assert kitchen.relatedness("oven", "wine glass") == pytest.approx(0.664)
    with pytest.raises(SemanticError, match="does not know class 'teddy bear'"):
        office.relatedness("teddy bear", "cup")
    with pytest.raises(SemanticError, match="no such model"):
        load_model("paper-bathroom")


def test_save_load_round_trip(tmp_path: Path) -> None:
    params = TrainingParams(epochs=5)
    state = train(synthetic_corpus(40), params)
    rooms = {"bedroom": {"bed": 1.0, "teddy bear": 0.5}, "kitchen": {"cup": 0.25}}
    model = SemanticModel.from_state("m", state, params, {"sha256": "x"}, [{"built": "test"}],
                                     rooms=rooms)
    path = tmp_path / "m.json"
    model.save(path)
    back = SemanticModel.load(path)
    assert back.rooms == rooms
    plain = tmp_path / "plain.json"  # no room table: none written, none read
    SemanticModel.from_state("m", state, params, {"sha256": "x"}, []).save(plain)
    assert "rooms" not in json.loads(plain.read_text())
    assert SemanticModel.load(plain).rooms == {}
    assert back.classes == model.classes
    assert np.allclose(back.matrix, model.matrix, equal_nan=True, atol=1e-6)
    assert back.state is not None and np.array_equal(back.state.vectors, state.vectors)
    assert back.training == params.to_dict() and back.provenance == [{"built": "test"}]
    with pytest.raises(SemanticError, match="exists"):
        model.save(path)
    document = json.loads(path.read_text())
    document["format_version"] = 99
    path.write_text(json.dumps(document))
    with pytest.raises(SemanticError, match="format version 99"):
        SemanticModel.load(path)
    path.write_text('{"hello": 1}')
    with pytest.raises(SemanticError, match="not an objnav semantic model"):
        SemanticModel.load(path)


def test_combined_model_takes_the_larger_value() -> None:
    office, kitchen = load_model("paper-office"), load_model("paper-kitchen")
    both = combine([office, kitchen])
    assert set(both.classes) == set(office.classes) | set(kitchen.classes)
    assert both.relatedness("cup", "book") == 1.0
    assert both.relatedness("cup", "sink") == 0.0  # never seen together
    assert math.isnan(both.matrix[0, 0])


def test_reliability_and_comparison() -> None:
    params = TrainingParams(epochs=30)
    model = SemanticModel.from_state("m", train(synthetic_corpus(), params), params, {}, [])
    report = reliability(model, synthetic_images(80, seed=9), ["keyboard", "cup"])
    keyboard, cup = report.per_class
    assert keyboard.images > 20 and cup.images > 20
    assert keyboard.top3_accuracy == 1.0 and cup.top3_accuracy == 1.0
    assert report.to_json()["overall"]["top3_accuracy"] == 1.0
    assert "definition" in report.to_json()
    rows = compare(model, model)
    assert all(r.top3_agreement == 1.0 for r in rows)
    office = load_model("paper-office")
    with pytest.raises(SemanticError, match="does not know class 'giraffe'"):
        reliability(office, synthetic_images(5), ["giraffe"])
