"""The one thing pyproject.toml cannot say: the repository's ``datasets/`` folder (models, scenes,
import profiles, the Foxglove layout, small TUM files) ships inside the package as
``objnav/_datasets``, where ``objnav.paths`` finds it through importlib.resources. It stays a
top-level folder in the repository but never a top-level ``datasets`` package, which would shadow
Hugging Face's."""

from setuptools import find_namespace_packages, setup

DATASETS = "objnav._datasets"

setup(
    packages=[*find_namespace_packages(include=["objnav*", "recorders*", "replay*", "bench*"]), DATASETS,
              # Its folders too, which setuptools would otherwise warn are importable but absent.
              *(f"{DATASETS}.{name}" for name in find_namespace_packages(where="datasets"))],
    package_dir={DATASETS: "datasets"},
)
