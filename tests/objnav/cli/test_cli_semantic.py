"""`objnav corpus …` and `objnav model …` end to end on small annotation files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.objnav.cli.test_cli import assert_one_line_error, run
from tests.objnav.semantic.fixtures import synthetic_images


def write_coco(path: Path, count: int, seed: int) -> Path:
    images = synthetic_images(count, seed)
    names = sorted({n for i in images for n, _ in i.objects})
    ids = {n: k + 1 for k, n in enumerate(names)}
    annotations = [
        {"image_id": k, "category_id": ids[n], "bbox": [b[0], b[1], b[2] - b[0], b[3] - b[1]]}
        for k, image in enumerate(images) for n, b in image.objects]
    path.write_text(json.dumps({
        "images": [{"id": k, "file_name": f"{k}.jpg"} for k in range(len(images))],
        "categories": [{"id": i, "name": n} for n, i in ids.items()],
        "annotations": annotations}))
    return path


def test_corpus_model_show_eval_compare(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    train = write_coco(tmp_path / "train.json", 200, 0)
    held_out = write_coco(tmp_path / "test.json", 60, 1)
    corpus = tmp_path / "c.parquet"
    code, out, _ = run(capsys, "corpus", "build", "--coco", train, "-o", corpus)
    assert code == 0 and "10 classes" in out and "min count 2" in out
    model = tmp_path / "m.json"
    code, out, _ = run(capsys, "model", "build", "--corpus", corpus, "--epochs", "20", "-o", model)
    assert code == 0 and "10 classes" in out
    code, out, _ = run(capsys, "model", "show", model, "--png", tmp_path / "h.png")
    assert code == 0 and "| keyboard |" in out and (tmp_path / "h.png").exists()
    assert "rooms:" not in out  # COCO images carry no place type
    code, out, _ = run(capsys, "model", "show", "default", "--classes", "bed", "teddy bear")
    assert code == 0 and "| class | bedroom |" in out and "| teddy bear | 0.49 |" in out
    code, out, _ = run(capsys, "model", "eval", model, "--coco", held_out, "--json",
                       "--png", tmp_path / "r.png")
    assert code == 0
    report = json.loads(out)
    assert report["overall"]["top3_accuracy"] >= 0.8
    assert set(report["classes"]) >= {"keyboard", "cup"} and "definition" in report
    assert (tmp_path / "r.png").exists()
    code, out, _ = run(capsys, "model", "eval", "paper-office", "--coco", held_out)
    assert code == 0 and "| **overall** |" in out
    torch_model = tmp_path / "t.json"
    code, _, _ = run(capsys, "model", "build", "--coco", train, "--trainer", "torch",
                     "--epochs", "20", "-o", torch_model)
    assert code == 0
    code, out, _ = run(capsys, "model", "compare", model, torch_model)
    assert code == 0 and "mean rho" in out


def test_bad_inputs(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "x.parquet"
    code, _, err = run(capsys, "corpus", "build", "-o", out)
    assert_one_line_error(code, err, "give exactly one source")
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    code, _, err = run(capsys, "corpus", "build", "--coco", broken, "-o", out)
    assert_one_line_error(code, err, str(broken), "not JSON")
    code, _, err = run(capsys, "corpus", "build", "--yolo", tmp_path, "-o", out)
    assert_one_line_error(code, err, "--yolo needs --names")
    lonely = tmp_path / "lonely.json"
    lonely.write_text(json.dumps({"images": [{"id": 1}], "categories": [{"id": 1, "name": "cup"}],
                                  "annotations": [{"image_id": 1, "category_id": 1,
                                                   "bbox": [0, 0, 1, 1]}]}))
    code, _, err = run(capsys, "model", "build", "--coco", lonely, "-o", tmp_path / "m.json")
    assert_one_line_error(code, err, "corpus is empty")
    code, _, err = run(capsys, "model", "show", "paper-office", "--classes", "giraffe")
    assert_one_line_error(code, err, "does not know class 'giraffe'")
    code, _, err = run(capsys, "model", "show", tmp_path / "none.json")
    assert_one_line_error(code, err, "no such model file")


def test_default_model_regenerates_byte_for_byte(capsys: pytest.CaptureFixture[str],
                                                 tmp_path: Path) -> None:
    from objnav.semantic.paper import load_model

    outputs = []
    for name in ("a.json", "b.json"):
        path = tmp_path / name
        code, _, _ = run(capsys, "model", "default", "--scenes", "2", "--views", "12",
                         "--min-count", "1", "--epochs", "5", "-o", path)
        assert code == 0
        outputs.append(path.read_bytes())
    assert outputs[0] == outputs[1]
    shipped = load_model("default")
    assert shipped.provenance[0]["command"] == (
        "objnav model default --scenes 40 --first-scene 1000 --views 80 --min-count 20 --seed 0")
    assert {"cup", "keyboard", "teddy bear", "mouse"} <= set(shipped.classes)
