"""The allocation service (docs/service.md): an interfaces-level package over the library,
which never imports it.

- `app.py`: the FastAPI app (`create_app`), `taskstream serve` runs it;
- `sessions.py`: a session, its checks and its thread; `store.py`: SQLite;
- `models.py`: the JSON bodies (the OpenAPI schema); `errors.py`: the 4xx shape;
- `settings.py`: flags and environment variables; `client.py`: `Client` (httpx).

Needs the `service` extra (FastAPI, uvicorn, httpx); the names below are imported
when first used, so that `settings` is there without it.
"""

from __future__ import annotations

__all__ = ["Client", "ServiceError", "ServiceSettings", "create_app"]


def __getattr__(name: str):
    if name in ("Client", "ServiceError"):
        from . import client

        return getattr(client, name)
    if name == "create_app":
        from .app import create_app

        return create_app
    if name == "ServiceSettings":
        from .settings import ServiceSettings

        return ServiceSettings
    raise AttributeError(f"module 'taskstream.service' has no attribute {name!r}")
