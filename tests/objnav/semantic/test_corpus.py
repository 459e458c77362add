from __future__ import annotations

from pathlib import Path

import pytest

from objnav.semantic.corpus import Corpus, ImageObjects, image_sentences
from objnav.semantic.errors import SemanticError


def box(x: float, y: float) -> tuple[float, float, float, float]:
    return (x - 0.5, y - 0.5, x + 0.5, y + 0.5)


TABLE_1 = ImageObjects("paper", "table-1", (
    ("keyboard", box(0, 0)), ("tv", box(0, -2)), ("mouse", box(2.5, 0)), ("chair", box(-1, 4))))


def test_table_1_exactly() -> None:
    assert [" ".join(s.words) for s in image_sentences(TABLE_1)] == [
        "keyboard tv mouse chair", "tv keyboard mouse chair", "mouse keyboard tv chair",
        "chair keyboard mouse tv"]


def test_ties_break_by_class_name_then_position() -> None:
    image = ImageObjects("t", "ties", (("cup", box(0, 0)), ("vase", box(1, 0)),
                                       ("book", box(-1, 0)), ("book", box(0, 1))))
    first = image_sentences(image)[0]
    assert first.words == ("cup", "book", "book", "vase")
    reordered = ImageObjects("t", "ties", tuple(reversed(image.objects)))
    by_anchor = {s.words[0] + str(i): s.words for i, s in enumerate(image_sentences(reordered))}
    assert by_anchor["cup3"] == first.words


def test_filters_and_provenance() -> None:
    images = [TABLE_1, ImageObjects("office.json", "7", (("cup", box(0, 0)), ("book", box(1, 1))),
                                    "office"),
              ImageObjects("k.json", "8", (("cup", box(0, 0)), ("bowl", box(1, 1))), "kitchen"),
              ImageObjects("x", "alone", (("cup", box(0, 0)),))]
    corpus = Corpus.from_images(images)
    assert len(corpus) == 8  # the image with one object makes no sentence
    assert corpus.class_counts()["cup"] == 2
    office = corpus.filtered(place_type="office")
    assert [s.words for s in office.sentences] == [("cup", "book"), ("book", "cup")]
    assert office.sentences[0].source == "office.json" and office.sentences[0].image_id == "7"
    frequent = corpus.filtered(min_count=2)
    assert len(frequent) == 0  # only cup is frequent, and a lone class makes no pairs
    assert corpus.filtered(min_count=1).sha256() == corpus.sha256()


def test_parquet_round_trip(tmp_path: Path) -> None:
    corpus = Corpus.from_images([TABLE_1])
    path = tmp_path / "c.parquet"
    corpus.write_parquet(path)
    assert Corpus.read_parquet(path) == corpus
    with pytest.raises(SemanticError, match="exists"):
        corpus.write_parquet(path)
    bad = tmp_path / "bad.parquet"
    bad.write_text("nope")
    with pytest.raises(SemanticError, match="not a Parquet corpus"):
        Corpus.read_parquet(bad)


def test_place_shares_count_images_not_sentences() -> None:
    images = [ImageObjects("s", "1", (("bed", box(0, 0)), ("teddy bear", box(1, 0))), "bedroom"),
              ImageObjects("s", "2", (("bed", box(0, 0)), ("clock", box(1, 0)),
                                      ("clock", box(2, 0))), "bedroom"),
              ImageObjects("s", "3", (("cup", box(0, 0)), ("bowl", box(1, 0))), "kitchen"),
              TABLE_1]  # no place type: left out
    shares = Corpus.from_images(images).place_shares()
    assert shares == {"bedroom": {"bed": 1.0, "clock": 0.5, "teddy bear": 0.5},
                      "kitchen": {"bowl": 1.0, "cup": 1.0}}
