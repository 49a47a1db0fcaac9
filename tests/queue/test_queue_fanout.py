"""Fan-out over two worker processes; the same trajectories as the local executor."""

from __future__ import annotations

import time
from collections.abc import AsyncIterator

import pytest
from queue_helpers import make_candidates, wait_until
from redis.asyncio import Redis

from services.common.clock import now_ms
from services.common.schemas.rollout import Belief
from services.planner.executors.local import LocalExecutor
from services.planner.executors.redis_executor import RedisExecutor
from services.rollout_queue.connection import connect
from services.rollout_queue.keys import QueueKeys


@pytest.fixture
async def executor(redis_url: str, keys: QueueKeys) -> AsyncIterator[RedisExecutor]:
    ex = RedisExecutor(connect(redis_url), keys, url=redis_url, candidates_per_job=3)
    yield ex
    await ex.aclose()


async def test_fan_out_and_gather_matches_local(
    executor: RedisExecutor,
    spawn_worker: object,
    belief: Belief,
    aredis: Redis,
    keys: QueueKeys,
) -> None:
    spawn_worker()  # type: ignore[operator]
    spawn_worker()  # type: ignore[operator]
    await wait_until(lambda: _workers(executor, 2), 15, "two live workers")
    candidates = make_candidates(10, seed=3)
    local = LocalExecutor(workers=0)
    served: set[str] = set()
    for seed in (42, 123, 256, 7, 8, 9):
        result, timing = await executor.run_timed(belief, candidates, seed, now_ms() + 5000)
        expected = await local.run(belief, candidates, seed, now_ms() + 5000)
        assert result.missing == [] and result.degraded == []
        assert result.trajectories == expected.trajectories
        assert timing.replies == 4  # 10 candidates, 3 per job
        served |= timing.workers
    assert len(served) == 2, f"both workers should have served jobs, got {served}"
    # Nothing is left behind: no belief, no reply list, nothing pending.
    leftovers = [k async for k in aredis.scan_iter(match=f"{keys.prefix}:belief:*")]
    leftovers += [k async for k in aredis.scan_iter(match=f"{keys.prefix}:reply:*")]
    assert leftovers == []
    groups = await aredis.xinfo_groups(keys.stream)
    assert [int(g["pending"]) for g in groups] == [0]
    await local.aclose()


async def test_status_counts_live_workers(executor: RedisExecutor, spawn_worker: object) -> None:
    status = await executor.status()
    assert status["ready"] is False and status["workers"] == 0 and status["redis_ok"] is True
    assert "no rollout worker" in status["error"]
    proc = spawn_worker()  # type: ignore[operator]
    await wait_until(lambda: _workers(executor, 1), 15, "one live worker")
    assert (await executor.status())["ready"] is True
    proc.terminate()  # a clean exit removes the worker at once, without waiting for its TTL
    proc.wait(10)
    assert proc.returncode == 0
    assert (await executor.status())["workers"] == 0


async def test_no_live_worker_fails_fast(executor: RedisExecutor, belief: Belief) -> None:
    from services.planner.executors.base import ExecutorUnavailable

    t0 = time.perf_counter()
    with pytest.raises(ExecutorUnavailable, match="no rollout worker is alive"):
        await executor.run(belief, make_candidates(4), 1, now_ms() + 10_000)
    assert time.perf_counter() - t0 < 3.0  # at once, not at the 10 s deadline


async def test_past_deadline_queues_nothing(
    executor: RedisExecutor, belief: Belief, aredis: Redis, keys: QueueKeys
) -> None:
    result = await executor.run(belief, make_candidates(3), 1, now_ms() - 1)
    assert result.missing == [0, 1, 2] and result.degraded == ["rollout_deadline"]
    assert not await aredis.exists(keys.stream)


async def _workers(executor: RedisExecutor, n: int) -> bool:
    return bool((await executor.status())["workers"] == n)


async def test_a_perceived_belief_round_trips_and_matches_local(
    executor: RedisExecutor, spawn_worker: object, belief: Belief
) -> None:
    """The known fixtures reach the workers: the map they simulate in is the agent's."""
    from services.sim.scenes import load_layout

    spawn_worker()  # type: ignore[operator]
    await wait_until(lambda: _workers(executor, 1), 15, "a live worker")
    fixtures = sorted(load_layout(belief.scene.name).fixture_ids)
    candidates = make_candidates(10, seed=5)
    local = LocalExecutor(workers=0)
    outcomes = []
    for known in ([], fixtures[: len(fixtures) // 2], None):
        b = Belief.model_validate({**belief.model_dump(), "known_fixtures": known})
        result = await executor.run(b, candidates, 11, now_ms() + 5000)
        expected = await local.run(b, candidates, 11, now_ms() + 5000)
        assert result.missing == [] and result.trajectories == expected.trajectories
        outcomes.append(expected.trajectories)
    assert outcomes[0] != outcomes[2], "walls alone should simulate differently from the layout"
    await local.aclose()
