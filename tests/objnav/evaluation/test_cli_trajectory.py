"""`objnav eval trajectory` from TUM files: the numbers, --json, --png, and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from objnav.cli.main import main
from objnav.paths import datasets_dir

FOLDER = datasets_dir() / "tum-fr1_xyz"
GT, EST = FOLDER / "groundtruth.txt", FOLDER / "rgbdslam.txt"


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    try:
        code = main(["eval", "trajectory", *(str(a) for a in args)])
    except SystemExit as exit_:
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str, *fragments: str) -> None:
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_the_reference_figures_in_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--gt", GT, "--est", EST)
    assert code == 0
    ate_line = next(line for line in out.splitlines() if line.startswith("ATE [m]"))
    assert ate_line.split()[2:5] == ["tum", "786", "0.013473"]
    assert "RPE per frame [m]" in out and "RPE per second [deg]" in out
    code, out, _ = run(capsys, "--gt", GT, "--est", EST, "--json", "--align", "none",
                       "--max-diff", "0.01")
    assert code == 0
    result = json.loads(out)
    assert result["ate"]["pairs"] == 785
    assert result["ate"]["rmse"] == pytest.approx(0.020079, abs=5e-7)
    assert result["association"] == {"method": "tum", "max_diff_s": 0.01, "offset_s": 0.0,
                                     "pairs": 785}
    assert result["alignment"]["method"] == "none"
    assert result["rpe"]["per_second"]["definition"] == "tum"
    assert result["gt"]["poses"] == 3000 and result["est"]["poses"] == 788


def test_evo_association_and_rpe(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--gt", GT, "--est", EST, "--json", "--association", "evo",
                       "--align", "sim3")
    assert code == 0
    result = json.loads(out)
    assert result["ate"]["rmse"] == pytest.approx(0.01339405487426924, abs=1e-9)
    assert result["alignment"]["scale"] == pytest.approx(1.0079236662, abs=1e-9)
    assert result["rpe"]["per_frame"]["definition"] == "evo"
    assert result["rpe"]["per_frame"]["pairs"] == 785
    code, out, _ = run(capsys, "--gt", GT, "--est", EST, "--json", "--association", "evo",
                       "--rpe", "tum")
    assert json.loads(out)["rpe"]["per_frame"]["pairs"] == 783


def test_offset_shifts_the_estimate(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--gt", GT, "--est", EST, "--json", "--offset", "0.5")
    assert code == 0
    shifted = json.loads(out)
    assert shifted["association"]["offset_s"] == 0.5
    assert shifted["ate"]["rmse"] > 0.03  # half a second of lag is a worse fit


def test_png_is_written_and_not_overwritten(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    png = tmp_path / "ate.png"
    code, _, _ = run(capsys, "--gt", GT, "--est", EST, "--png", png)
    assert code == 0 and png.read_bytes().startswith(b"\x89PNG")
    code, _, err = run(capsys, "--gt", GT, "--est", EST, "--png", png)
    one_line_error(code, err, str(png), "exists (use --force")
    code, _, _ = run(capsys, "--gt", GT, "--est", EST, "--png", png, "--force")
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ate.png"]


def test_bad_input_is_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text("1305031102.16 1 2 3 0 0 0 1\n1305031102.2 1 2 oops 0 0 0 1\n")
    code, _, err = run(capsys, "--gt", GT, "--est", bad)
    one_line_error(code, err, f"{bad}:2:", "'oops' is not a number")

    far = tmp_path / "far.txt"
    far.write_text("10 0 0 0 0 0 0 1\n11 0 0 0 0 0 0 1\n")
    code, _, err = run(capsys, "--gt", GT, "--est", far, "--max-diff", "0.05")
    one_line_error(code, err, str(GT), str(far), "--max-diff 0.05 s", "0 pairs")

    code, _, err = run(capsys, "--gt", tmp_path / "none.txt", "--est", EST)
    one_line_error(code, err, "none.txt: no such file")
    code, _, err = run(capsys, "--gt", GT, "--est-topic", "/slam/pose")
    one_line_error(code, err, "--est-topic /slam/pose needs --log")
    code, _, err = run(capsys, "--gt", GT, "--est", EST, "--log", tmp_path / "x.mcap")
    one_line_error(code, err, "neither --gt-topic nor --est-topic")
    code, _, err = run(capsys, "--gt", GT, "--est", EST, "--align", "affine")
    one_line_error(code, err, "invalid choice: 'affine'")
    code, _, err = run(capsys, "--gt", GT, "--gt-topic", "/x", "--est", EST)
    one_line_error(code, err, "not allowed with argument")
