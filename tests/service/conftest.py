"""The service's fixtures: an app on a store in the test's folder, called in process."""

from __future__ import annotations

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")

from fastapi.testclient import TestClient  # noqa: E402

from taskstream.service import Client, ServiceSettings, create_app  # noqa: E402


@pytest.fixture
def make_client(tmp_path):
    """make_client(**settings) -> a Client of an app over tmp_path's store; the app's
    lifespan runs, and ends with the test."""
    opened = []

    def make(**settings):
        settings.setdefault("store", str(tmp_path / "sessions.sqlite"))
        settings.setdefault("import_paths", "tests.service")  # helpers' allocators
        settings.setdefault("search_processes", 0)  # threads here: no process to start
        app = create_app(ServiceSettings(**settings))
        http = TestClient(app)
        http.__enter__()
        opened.append(http)
        return Client(http=http)

    def stop(client):
        """Stop the app under `client` (its lifespan ends, as a service's would)."""
        opened.remove(client.http)
        client.http.__exit__(None, None, None)

    make.stop = stop
    yield make
    for http in opened:
        http.__exit__(None, None, None)


@pytest.fixture
def client(make_client):
    return make_client()
