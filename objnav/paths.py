"""Where objnav's data folder is."""

from __future__ import annotations

import os
from pathlib import Path

from objnav.errors import ObjnavError

ENVIRONMENT_VARIABLE = "OBJNAV_DATASETS"


def datasets_dir() -> Path:
    """``$OBJNAV_DATASETS``, or the ``datasets/`` folder of the source tree objnav runs from."""
    configured = os.environ.get(ENVIRONMENT_VARIABLE)
    folder = Path(configured) if configured else Path(__file__).resolve().parent.parent / "datasets"
    if not folder.is_dir():
        raise ObjnavError(f"{folder}: objnav's datasets folder is missing "
                          f"(set {ENVIRONMENT_VARIABLE})")
    return folder
