from __future__ import annotations

import httpx
import pytest

from clients.agent.client import AsyncPlannerClient, PlannerClient, PlannerError
from clients.agent.loop import run_episode
from services.common.background import free_port
from tests.planner.factories import easy_start, plan_request


async def test_async_client_against_the_app(http: httpx.AsyncClient, app) -> None:  # type: ignore[no-untyped-def]
    client = AsyncPlannerClient(transport=httpx.ASGITransport(app=app), base_url="http://p")
    try:
        resp = await client.plan(plan_request())
        assert resp.sequence[0] == resp.action
        with pytest.raises(PlannerError) as err:
            await client.plan(plan_request(scene={"name": "FloorPlan999"}))
        assert err.value.status == 422
    finally:
        await client.aclose()


def test_sync_client_over_loopback(live_server: str) -> None:
    with PlannerClient(live_server) as client:
        assert client.healthy()
        resp = client.plan(plan_request(K=10))
        assert len(resp.candidates) == 10


def test_client_retries_connection_errors_then_gives_up() -> None:
    port = free_port()  # nothing listens there
    with PlannerClient(f"http://127.0.0.1:{port}", retries=2, backoff_s=0.01) as client:
        assert not client.healthy()
        with pytest.raises(httpx.ConnectError):
            client.plan(plan_request())


def test_full_episode_over_http_reaches_an_easy_goal(live_server: str) -> None:
    target, start = easy_start("FloorPlan201")
    with PlannerClient(live_server) as client:
        run = run_episode(
            client.plan,
            scene="FloorPlan201",
            placement_seed=0,
            target_type=target,
            start=start,
            seed=42,
            max_steps=40,
        )
    assert run.success, [s.action for s in run.log]
    assert run.steps <= 40
    assert all(s.latency_ms > 0 for s in run.log)
