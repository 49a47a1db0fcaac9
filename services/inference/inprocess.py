"""Run the inference app in this process and talk to it over httpx.ASGITransport.

httpx's ASGI transport does not run the lifespan, so this enters it and waits for /readyz.
Used by the benchmark and by tests that exercise the real HTTP stack without a socket.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import httpx
from fastapi import FastAPI

BASE_URL = "http://inference.local"


async def wait_ready(client: httpx.AsyncClient, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        resp = await client.get("/readyz")
        if resp.status_code == 200:
            return
        error = resp.json().get("error")
        if error:
            raise RuntimeError(f"inference backends failed to load: {error}")
        if time.monotonic() > deadline:
            raise TimeoutError("inference backends did not load in time")
        await asyncio.sleep(0.05)


@asynccontextmanager
async def running(app: FastAPI, timeout_s: float = 120.0) -> AsyncIterator[httpx.AsyncClient]:
    """An AsyncClient on `app` with its lifespan entered and its backends loaded."""
    async with (
        app.router.lifespan_context(app),
        httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url=BASE_URL) as client,
    ):
        await wait_ready(client, timeout_s)
        yield client
