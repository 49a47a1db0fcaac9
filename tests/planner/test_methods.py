from __future__ import annotations

import asyncio

import pytest

from services.common.schemas.plan import Method
from services.planner.core import PlanError, Planner, embedded_planner
from services.planner.executors.local import LocalExecutor
from tests.planner.factories import plan_request


class CountingExecutor(LocalExecutor):
    """The real inline executor, counting what it is asked to simulate."""

    def __init__(self) -> None:
        super().__init__(workers=0)
        self.calls: list[int] = []

    async def run(self, belief, candidates, seed, deadline_unix_ms):  # type: ignore[no-untyped-def]
        self.calls.append(len(candidates))
        return await super().run(belief, candidates, seed, deadline_unix_ms)


@pytest.fixture
def counting() -> tuple[Planner, CountingExecutor]:
    ex = CountingExecutor()
    return embedded_planner(ex), ex


async def test_greedy_runs_no_rollout(counting: tuple[Planner, CountingExecutor]) -> None:
    planner, ex = counting
    resp = await planner.plan(plan_request(method="greedy"))
    assert ex.calls == []
    assert resp.rollouts == 0
    assert len(resp.candidates) == 1
    assert resp.candidates[0].score is None
    assert resp.action == resp.candidates[0].actions[0]


async def test_mcts_runs_k_rollouts(counting: tuple[Planner, CountingExecutor]) -> None:
    planner, ex = counting
    resp = await planner.plan(plan_request(method="mcts", K=50, H=5))
    assert resp.rollouts == 50
    assert sum(ex.calls) <= 50 and len(ex.calls) == 5  # five waves of ten
    ex.calls.clear()
    small = await planner.plan(plan_request(method="mcts", K=10, H=5))
    # the same budget as best-of-10, in five waves so that rewards guide the selection
    assert small.rollouts <= 10 and len(ex.calls) == 5
    assert all(len(c.actions) == 5 for c in resp.candidates)
    assert resp.action == resp.candidates[resp.chosen].actions[0]


async def test_random_ignores_scores(counting: tuple[Planner, CountingExecutor]) -> None:
    planner, ex = counting
    chosen = set()
    for seed in range(12):
        resp = await planner.plan(plan_request(method="random", seed=seed))
        assert all(c.score is None for c in resp.candidates)
        chosen.add(resp.chosen)
    assert ex.calls == []
    assert len(chosen) > 1  # the pick varies with the seed, not with any score


async def test_counterfactual_picks_the_best_scored(
    counting: tuple[Planner, CountingExecutor],
) -> None:
    planner, _ex = counting
    resp = await planner.plan(plan_request(K=10))
    scores = [c.score for c in resp.candidates]
    assert all(s is not None for s in scores)
    # The best score among the candidates whose first action is predicted free (if any).
    free = [
        c.score
        for c in resp.candidates
        if c.score is not None and c.outcome is not None and c.outcome.first_collision_step != 0
    ]
    assert resp.score == max(free or [s for s in scores if s is not None])
    assert resp.timing.total_ms >= resp.timing.simulate_ms


async def test_identical_candidates_are_simulated_once(
    counting: tuple[Planner, CountingExecutor],
) -> None:
    planner, ex = counting
    # At a very low temperature almost every sample is the same sequence.
    resp = await planner.plan(plan_request(K=16, temperature=0.01))
    distinct = {tuple(c.actions) for c in resp.candidates}
    assert ex.calls == [len(distinct)]
    assert len(distinct) < 16
    assert resp.rollouts == len(distinct)


async def test_heuristic_only_uses_uniform_candidates(
    counting: tuple[Planner, CountingExecutor],
) -> None:
    planner, _ = counting
    resp = await planner.plan(plan_request(method="heuristic_only", K=8))
    lps = {round(c.logprob, 9) for c in resp.candidates}
    assert len(lps) == 1  # uniform: every sequence is equally likely
    assert all(c.simulated for c in resp.candidates)


async def test_same_seed_same_answer() -> None:
    a = await embedded_planner(LocalExecutor(0)).plan(plan_request(K=10, seed=9))
    b = await embedded_planner(LocalExecutor(0)).plan(plan_request(K=10, seed=9))
    assert a.model_dump(exclude={"timing"}) == b.model_dump(exclude={"timing"})


async def test_process_pool_gives_the_inline_result() -> None:
    pool = LocalExecutor(workers=2)
    try:
        a = await embedded_planner(pool).plan(plan_request(K=10, seed=5))
    finally:
        await pool.aclose()
    b = await embedded_planner(LocalExecutor(0)).plan(plan_request(K=10, seed=5))
    assert a.model_dump(exclude={"timing"}) == b.model_dump(exclude={"timing"})


async def test_a_missed_deadline_is_flagged_and_still_answered() -> None:
    from tests.planner.test_deadline import SlowHeuristic

    pool = LocalExecutor(workers=2)
    try:
        await pool.warm_up()
        # The (local) proposer alone outlasts the 50 ms deadline: nothing can be simulated.
        planner = Planner(proposer=SlowHeuristic(0.08), executor=pool)
        resp = await planner.plan(plan_request(K=10, deadline_ms=50))
    finally:
        await pool.aclose()
    assert "rollout_deadline" in resp.degraded and "no_rollouts" in resp.degraded
    assert resp.rollouts == 0 and resp.action is not None


async def test_unknown_scene_is_a_plan_error() -> None:
    with pytest.raises(PlanError) as err:
        await embedded_planner(LocalExecutor(0)).plan(plan_request(scene={"name": "FloorPlan999"}))
    assert err.value.field == "scene.name"


@pytest.mark.parametrize("method", list(Method))
async def test_every_method_answers_with_a_valid_first_action(method: Method) -> None:
    resp = await embedded_planner(LocalExecutor(0)).plan(plan_request(method=method.value))
    assert resp.method is method
    assert resp.sequence[0] == resp.action


def test_the_belief_a_planner_returns_is_always_accepted_back() -> None:
    """The oracle's noise once put an Apple 1 m beyond FloorPlan1's wall; sent back as memory
    at step 28, the planner refused its own belief with a 422."""
    from clients.agent.loop import run_episode

    planner = embedded_planner(LocalExecutor(0))
    loop = asyncio.new_event_loop()
    try:
        run = run_episode(
            lambda r: loop.run_until_complete(planner.plan(r)),
            scene="FloorPlan1",
            placement_seed=0,
            target_type="Apple",
            seed=2,
            max_steps=40,
        )
    finally:
        loop.close()
    assert run.steps >= 29 or run.success
