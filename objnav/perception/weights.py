"""Weights files of learned detectors: found locally or not at all (nothing is downloaded).

torch imports lazily here and in the detectors, so importing ``objnav.perception`` (which every
command does through the brain) stays fast.
"""

from __future__ import annotations

import warnings
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.perception.errors import PerceptionError

if TYPE_CHECKING:
    import torch

# The extra file YOLOv5's and Ultralytics' TorchScript exports carry their metadata in (JSON:
# input size, stride, class names).
METADATA_FILE = "config.txt"


def error_line(err: BaseException) -> str:
    """One line of what went wrong: TorchScript's interpreter puts a traceback of the scripted
    code first and the error itself last."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    if not lines:
        return type(err).__name__
    line = lines[0]
    if line.startswith("The following operation failed in the TorchScript interpreter"):
        line = lines[-1]
    return line.removeprefix("RuntimeError: ")


def require_weights(path: Path, kind: str) -> Path:
    if not path.exists():
        raise PerceptionError(f"{path}: no such weights file (the {kind} detector reads local "
                              "weights only; nothing is downloaded)")
    if path.is_dir():
        raise PerceptionError(f"{path}: is a directory, not a {kind} weights file")
    return path


def is_torchscript(path: Path) -> bool:
    """Whether ``path`` is a TorchScript archive (torch.jit.save), not a pickled state dict
    (torch.save): both are zip files, only TorchScript carries code and constants."""
    if not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as archive:
        return any(name.endswith("/constants.pkl") or "/code/" in name
                   for name in archive.namelist())


def use_one_thread() -> None:
    """One intra-op thread: results that do not depend on the machine's core count (float
    reductions split across threads add in a different order)."""
    import torch

    torch.set_num_threads(1)


def load_torchscript(path: Path, kind: str,
                     extra_files: tuple[str, ...] = ()) -> tuple[torch.jit.ScriptModule, dict[str, bytes]]:
    """The module at ``path`` on the CPU, in eval mode, and the extra files it carries."""
    import torch

    require_weights(path, kind)
    if not is_torchscript(path):
        raise PerceptionError(f"{path}: not a TorchScript file (export the model with "
                              "torch.jit.script or torch.jit.trace and save it with torch.jit.save)")
    extras: dict[str, bytes] = {name: b"" for name in extra_files}
    try:
        with warnings.catch_warnings():
            # TorchScript is deprecated in favour of torch.export, but it is what detectors
            # are exported as (YOLOv5, Ultralytics, torchvision's scripting).
            warnings.simplefilter("ignore", DeprecationWarning)
            module = torch.jit.load(str(path), map_location="cpu", _extra_files=extras)
    except RuntimeError as err:
        raise PerceptionError(f"{path}: torch.jit.load failed: {error_line(err)}") from None
    module.eval()
    return module, {name: bytes(value) for name, value in extras.items() if value}
