"""Logs named by path or URL: local files are read where they are, anything else is fetched with
fsspec (``memory://``, ``s3://``, ``gcs://`` … whatever fsspec and its installed extras know)
into a temporary file, since the reader seeks through a local file by its index.

``http://`` and ``https://`` go through fsspec when its HTTP support (aiohttp) is installed, and
through the standard library otherwise, so a plain web server needs no extra.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from replay.errors import LogNotFoundError, ReplayError

LOCAL_SCHEMES = ("", "file")
HTTP_SCHEMES = ("http", "https")
# Filesystems that live inside one process: another process (a pool or Ray worker) would not
# see their files, so a batch fetches them before handing the log over.
IN_PROCESS_SCHEMES = ("memory",)
BLOCK = 1 << 20
HTTP_TIMEOUT_S = 60.0


def scheme_of(source: str) -> str:
    head, sep, _ = source.partition("://")
    return head.lower() if sep and head.isascii() and head.replace("+", "").isalnum() else ""


def is_local(source: str) -> bool:
    return scheme_of(source) in LOCAL_SCHEMES


def local_path(source: str) -> Path:
    """The path of a local source: a plain path or a ``file://`` URL."""
    if scheme_of(source) == "file":
        return Path(urllib.parse.unquote(urllib.parse.urlparse(source).path))
    return Path(source)


def _file_name(source: str) -> str:
    name = Path(urllib.parse.urlparse(source).path).name
    return name if name.endswith(".mcap") else f"{name or 'log'}.mcap"


def _copy(stream: IO[bytes], target: Path) -> None:
    with open(target, "wb") as out:
        shutil.copyfileobj(stream, out, BLOCK)


def _download_http(source: str, target: Path) -> None:
    try:
        with urllib.request.urlopen(source, timeout=HTTP_TIMEOUT_S) as response:
            _copy(response, target)
    except urllib.error.HTTPError as err:
        if err.code == 404:
            raise LogNotFoundError(f"{source}: no such file (HTTP 404)") from None
        raise ReplayError(f"{source}: HTTP {err.code} {err.reason}") from None
    except (urllib.error.URLError, TimeoutError, OSError) as err:
        reason = getattr(err, "reason", None) or err
        raise ReplayError(f"{source}: cannot fetch: {reason}") from None


def download(source: str, target: Path) -> None:
    """Copy the log at ``source`` (a URL) to the local file ``target``."""
    scheme = scheme_of(source)
    try:
        import fsspec  # type: ignore[import-untyped]

        opened = fsspec.open(source, "rb")
    except ImportError as err:  # fsspec itself, or the extra this protocol needs
        if scheme in HTTP_SCHEMES:
            _download_http(source, target)
            return
        raise ReplayError(f"{source}: reading {scheme}:// URLs needs {err.name or 'an fsspec extra'}"
                          f" ({err})") from None
    except ValueError as err:  # fsspec: "Protocol not known"
        raise ReplayError(f"{source}: {err}") from None
    try:
        with opened as stream:
            _copy(stream, target)
    except FileNotFoundError:
        raise LogNotFoundError(f"{source}: no such file") from None
    except OSError as err:
        raise ReplayError(f"{source}: cannot fetch: {err}") from None


@contextlib.contextmanager
def fetched(source: str) -> Iterator[Path]:
    """A local, seekable file holding the log at ``source``: the file itself when it is local,
    else a temporary copy, removed afterwards."""
    if is_local(source):
        yield local_path(source)
        return
    with tempfile.TemporaryDirectory(prefix="objnav-fetch-") as folder:
        target = Path(folder) / _file_name(source)
        download(source, target)
        yield target


__all__ = ["download", "fetched", "is_local", "local_path", "scheme_of"]
