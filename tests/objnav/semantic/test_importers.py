from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from objnav.semantic.errors import SemanticError
from objnav.semantic.importers import ImportReport, load_coco, load_voc, load_yolo
from objnav.semantic.names import normalise


def test_name_table() -> None:
    assert normalise("tvmonitor") == "tv"
    assert normalise("diningtable") == "dining table"
    assert normalise("pottedplant") == "potted plant"
    assert normalise("Potted_Plant") == "potted plant"
    assert normalise("sofa") == "couch"
    assert normalise("cup") == "cup"
    assert normalise("spaceship") is None


def test_coco(tmp_path: Path) -> None:
    path = tmp_path / "instances.json"
    path.write_text(json.dumps({
        "images": [{"id": 1, "file_name": "a.jpg"}, {"id": 2, "file_name": "b.jpg"}],
        "categories": [{"id": 62, "name": "chair"}, {"id": 47, "name": "cup"},
                       {"id": 99, "name": "spaceship"}],
        "annotations": [
            {"image_id": 1, "category_id": 62, "bbox": [10, 10, 20, 40]},
            {"image_id": 1, "category_id": 47, "bbox": [50, 10, 10, 10]},
            {"image_id": 2, "category_id": 99, "bbox": [0, 0, 5, 5]},
        ]}))
    report = ImportReport()
    images = load_coco(path, report)
    assert [i.image_id for i in images] == ["a.jpg", "b.jpg"]
    assert images[0].objects == (("chair", (10.0, 10.0, 30.0, 50.0)),
                                 ("cup", (50.0, 10.0, 60.0, 20.0)))
    assert report.skipped == {"spaceship": 1}
    assert "skipped 1 objects" in report.line()
    path.write_text('{"images": []}')
    with pytest.raises(SemanticError, match="not COCO instances JSON"):
        load_coco(path)
    path.write_text("{")
    with pytest.raises(SemanticError, match="not JSON"):
        load_coco(path)


def test_voc(tmp_path: Path) -> None:
    (tmp_path / "001.xml").write_text(
        "<annotation><filename>001.jpg</filename>"
        "<object><name>tvmonitor</name><bndbox><xmin>1</xmin><ymin>2</ymin><xmax>30</xmax>"
        "<ymax>40</ymax></bndbox></object>"
        "<object><name>diningtable</name><bndbox><xmin>5</xmin><ymin>50</ymin><xmax>90</xmax>"
        "<ymax>99</ymax></bndbox></object></annotation>")
    (images,) = load_voc(tmp_path)
    assert [name for name, _ in images.objects] == ["tv", "dining table"]
    (tmp_path / "002.xml").write_text("<annotation><object><name>cup</name></object></annotation>")
    with pytest.raises(SemanticError, match=r"002\.xml: an <object> without"):
        load_voc(tmp_path)


def test_yolo_scales_to_the_image(tmp_path: Path) -> None:
    labels, pictures = tmp_path / "labels", tmp_path / "images"
    labels.mkdir()
    pictures.mkdir()
    Image.fromarray(np.zeros((100, 200, 3), np.uint8)).save(pictures / "x.jpg")
    (labels / "x.txt").write_text("0 0.5 0.5 0.1 0.2\n1 0.25 0.5 0.1 0.1\n")
    names = tmp_path / "names.txt"
    names.write_text("mouse\nkeyboard\n")
    (image,) = load_yolo(labels, names)
    assert image.objects[0] == ("mouse", pytest.approx((90.0, 40.0, 110.0, 60.0)))
    (labels / "x.txt").write_text("7 0.5 0.5 0.1 0.2\n")
    with pytest.raises(SemanticError, match=r"x.txt:1: class 7 is not in"):
        load_yolo(labels, names)
    (labels / "x.txt").write_text("0 0.5 zero\n")
    with pytest.raises(SemanticError, match=r"x.txt:1: expected 'class cx cy w h'"):
        load_yolo(labels, names)
