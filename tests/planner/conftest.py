from __future__ import annotations

from collections.abc import AsyncIterator, Iterator

import httpx
import pytest
from fastapi import FastAPI

from services.common.background import BackgroundServer
from services.common.settings import Settings
from services.planner.app import create_app


@pytest.fixture
async def app() -> AsyncIterator[FastAPI]:
    application = create_app(Settings(local_workers=0, max_body_bytes=64 * 1024))
    async with application.router.lifespan_context(application):
        yield application


@pytest.fixture
async def http(app: FastAPI) -> AsyncIterator[httpx.AsyncClient]:
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://planner") as client:
        yield client


@pytest.fixture(scope="module")
def live_server() -> Iterator[str]:
    """The real app under uvicorn on loopback, with a two-process rollout pool."""
    with BackgroundServer(create_app(Settings(local_workers=2))) as srv:
        yield srv.url
