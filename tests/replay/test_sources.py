"""Logs by path or URL: file://, memory:// (fsspec), http:// (a local server)."""

from __future__ import annotations

import functools
import http.server
import threading
from collections.abc import Iterator
from pathlib import Path

import fsspec  # type: ignore[import-untyped]
import pytest

from replay.errors import LogNotFoundError, ReplayError
from replay.sources import fetched, is_local, scheme_of


@pytest.fixture
def memory_log(short_sim_log: Path) -> Iterator[str]:
    memory = fsspec.filesystem("memory")
    memory.pipe("/sources-test/short.mcap", short_sim_log.read_bytes())
    yield "memory://sources-test/short.mcap"
    memory.rm("/sources-test", recursive=True)


@pytest.fixture
def server(short_sim_log: Path) -> Iterator[str]:
    handler = functools.partial(http.server.SimpleHTTPRequestHandler,
                                directory=str(short_sim_log.parent))
    handler.log_message = lambda *args: None  # type: ignore[attr-defined]
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def test_schemes() -> None:
    assert scheme_of("runs/a.mcap") == "" and scheme_of("file:///a.mcap") == "file"
    assert scheme_of("HTTPS://x/a.mcap") == "https" and scheme_of("s3://b/a.mcap") == "s3"
    assert is_local("a.mcap") and is_local("file:///a.mcap") and not is_local("memory://a.mcap")


def test_local_paths_are_read_in_place(short_sim_log: Path) -> None:
    with fetched(str(short_sim_log)) as path:
        assert path == short_sim_log
    with fetched(short_sim_log.as_uri()) as path:
        assert path == short_sim_log


def test_urls_are_fetched_into_a_temporary_file(short_sim_log: Path, memory_log: str,
                                                server: str) -> None:
    for url in (memory_log, f"{server}/{short_sim_log.name}"):
        with fetched(url) as path:
            assert path != short_sim_log and path.read_bytes() == short_sim_log.read_bytes()
            kept = path
        assert not kept.exists()


def test_fetch_errors_name_the_url(server: str) -> None:
    with pytest.raises(LogNotFoundError, match=r"memory://nowhere/a\.mcap: no such file"), \
            fetched("memory://nowhere/a.mcap"):
        pass
    with pytest.raises(LogNotFoundError, match=r"/missing\.mcap: no such file \(HTTP 404\)"), \
            fetched(f"{server}/missing.mcap"):
        pass
    with pytest.raises(ReplayError, match=r"bogus://x\.mcap: Protocol not known: bogus"), \
            fetched("bogus://x.mcap"):
        pass
