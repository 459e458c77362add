"""The wheel works outside the checkout: built from the sources, installed in a fresh venv that
borrows this environment's dependencies, its main commands find the shipped data."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# What the wheel is built from (a copy, so that no build/ folder of the checkout leaks in).
SOURCES = ("objnav", "recorders", "replay", "bench", "datasets", "pyproject.toml", "setup.py", "README.md")


def _run(command: list[str], cwd: Path, env: dict[str, str]) -> str:
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{command} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """A venv with the wheel installed; returns its bin folder and the environment to run in."""
    root = tmp_path_factory.mktemp("wheel")
    source = root / "src"
    source.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, source / name, ignore=ignore)
        else:
            shutil.copy2(REPO / name, source / name)
    env = {k: v for k, v in os.environ.items()
           if k not in {"PYTHONPATH", "OBJNAV_DATASETS", "VIRTUAL_ENV"}}
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
          "--no-cache-dir", "-q", "-w", str(root / "dist"), str(source)], root, env)
    wheels = list((root / "dist").glob("objnav-*.whl"))
    assert len(wheels) == 1
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], root, env)
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     root, env).strip())
    # The dependencies come from this environment; its .pth files (the editable objnav of the
    # checkout) are not read from a path listed in a .pth file.
    borrowed = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    (site / "borrowed-dependencies.pth").write_text("".join(f"{p}\n" for p in borrowed))
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
          "--no-cache-dir", "-q", str(wheels[0])], root, env)
    return venv / "bin", env


def test_the_installed_package_and_data_are_the_wheels(installed: tuple[Path, dict[str, str]],
                                                        tmp_path: Path) -> None:
    bin_dir, env = installed
    where = _run([str(bin_dir / "python"), "-c",
                  "import objnav, objnav.paths; print(objnav.__file__); "
                  "print(objnav.paths.datasets_dir())"], tmp_path, env).split()
    venv = bin_dir.parent.resolve()
    assert all(Path(p).resolve().is_relative_to(venv) for p in where), where
    assert (Path(where[1]) / "models" / "default.json").is_file()


def test_model_show_default(installed: tuple[Path, dict[str, str]], tmp_path: Path) -> None:
    bin_dir, env = installed
    out = _run([str(bin_dir / "objnav"), "model", "show", "default"], tmp_path, env)
    assert "cup" in out


def test_import_list_profiles(installed: tuple[Path, dict[str, str]], tmp_path: Path) -> None:
    bin_dir, env = installed
    out = _run([str(bin_dir / "objnav"), "import", "--list-profiles"], tmp_path, env)
    for name in ("tum-rgbd", "realsense", "gazebo", "turtlebot3-kinect"):
        assert name in out


def test_record_sim(installed: tuple[Path, dict[str, str]], tmp_path: Path) -> None:
    bin_dir, env = installed
    out = _run([str(bin_dir / "objnav"), "record", "sim", "-o", "episode.mcap", "--max-time", "1",
                "--width", "64", "--height", "48"], tmp_path, env)
    assert "episode.mcap" in out
    info = _run([str(bin_dir / "objnav"), "info", "episode.mcap"], tmp_path, env)
    assert "/camera/color/image_raw" in info
