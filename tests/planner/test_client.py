from __future__ import annotations

import httpx
import pytest

from clients.agent.client import AsyncPlannerClient, PlannerClient, PlannerError
from clients.agent.loop import run_episode
from services.common.background import free_port
from services.common.schemas.plan import PlanRequest, PlanResponse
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


def test_a_connection_refused_is_retried_until_the_planner_is_up() -> None:
    """The request never reached a planner: sending it again is safe."""
    import threading
    import time

    from services.common.background import BackgroundServer
    from services.common.settings import Settings
    from services.planner.app import create_app

    port = free_port()
    server = BackgroundServer(create_app(Settings(local_workers=0)), port=port)
    starter = threading.Timer(0.5, server.__enter__)
    starter.start()
    try:
        with PlannerClient(f"http://127.0.0.1:{port}", retries=6, backoff_s=0.2) as client:
            t0 = time.perf_counter()
            resp = client.plan(plan_request())
            assert resp.action is not None and time.perf_counter() - t0 >= 0.4
    finally:
        starter.join()
        server.__exit__()


def test_a_timeout_is_never_retried() -> None:
    """A slow plan may still be running: sending it again would plan twice."""
    import asyncio
    import threading
    from collections.abc import Sequence

    from services.common.background import BackgroundServer
    from services.common.schemas.rollout import Belief, CandidateSpec
    from services.common.settings import Settings
    from services.planner.app import create_app
    from services.planner.executors.base import ExecutorResult
    from services.planner.executors.local import LocalExecutor

    class HeldExecutor(LocalExecutor):
        """The real inline executor, each plan held until released (a thread-safe gate)."""

        def __init__(self) -> None:
            super().__init__(workers=0)
            self.release = threading.Event()
            self.calls = 0

        async def run(
            self, belief: Belief, candidates: Sequence[CandidateSpec], seed: int, deadline: float
        ) -> ExecutorResult:
            self.calls += 1
            await asyncio.to_thread(self.release.wait, 10.0)
            return await super().run(belief, candidates, seed, deadline)

    executor = HeldExecutor()
    with BackgroundServer(create_app(Settings(local_workers=0), executor=executor)) as srv:
        try:
            with (
                PlannerClient(srv.url, timeout_s=0.3, retries=3, backoff_s=0.01) as client,
                pytest.raises(httpx.TimeoutException),
            ):
                client.plan(plan_request(deadline_ms=5000))
        finally:
            executor.release.set()
    assert executor.calls == 1


def test_a_goal_behind_furniture_needs_a_detour_that_the_planner_finds() -> None:
    """The straight line to the Bread crosses a counter (geodesic 3.4 m for 2.0 m as the crow
    flies): an agent that only moves ahead never gets there; counterfactual planning does."""
    import asyncio

    import numpy as np

    from services.common.actions import Action
    from services.planner.core import embedded_planner
    from services.planner.executors.local import LocalExecutor
    from services.sim.physics import segment_hits_boxes
    from services.sim.scenes import load_scene

    start = {"x": 0.3, "z": 2.45, "rotation": 225.0, "horizon": 0.0}
    scene = load_scene("FloorPlan11", 0)
    bread = next(o for o in scene.objects if o.object_type == "Bread")
    line = np.array([[start["x"], start["z"]]]), np.array([[bread.x, bread.z]])
    assert segment_hits_boxes(*line, scene.layout.blocking_array).any()

    planner = embedded_planner(LocalExecutor(0))
    loop = asyncio.new_event_loop()

    def plan(request: PlanRequest) -> PlanResponse:
        # The rollouts know the counter (the full map) and the score alone chooses: the
        # mechanism under test is the simulated detour. (With the defaults, the heuristic
        # stand-in does not find this detour in 100 steps on seeds 42, 1, 2 or 3:
        # docs/results/README.md.)
        request = request.model_copy(update={"belief": "full", "avoid_first_collision": False})
        return loop.run_until_complete(planner.plan(request))

    def only_ahead(request: PlanRequest) -> PlanResponse:
        return plan(request).model_copy(update={"action": Action.MOVE_AHEAD})

    episode = {"scene": "FloorPlan11", "placement_seed": 0, "target_type": "Bread"}
    try:
        planned = run_episode(plan, **episode, start=start, seed=42, max_steps=100)
        ahead = run_episode(only_ahead, **episode, start=start, seed=42, max_steps=100)
    finally:
        loop.close()
    assert planned.success and not ahead.success
