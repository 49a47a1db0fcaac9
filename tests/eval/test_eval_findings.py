"""Seed noise, pairwise findings, equal-compute rows and the causes of real collisions."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from clients.agent.loop import Step
from clients.eval.collisions import CAUSES, CollisionAudit, classify_collision
from clients.eval.harness import read_results
from clients.eval.metrics import mean_se, seed_se, sim_steps_per_plan
from clients.eval.report import render
from clients.eval.runner import EpisodeResult, MethodConfig, load_episodes, run_episode
from clients.eval.stats import pairwise
from clients.eval.suites import PAPER_TABLE1, get_suite

OLD_RESULTS = (
    Path(__file__).resolve().parents[2] / "docs" / "results" / "v1" / "table1" / "results.jsonl"
)


def _row(
    method: str, episode: int, seed: int, success: bool, collisions: int = 0
) -> dict[str, Any]:
    return {"method": method, "episode_id": f"e{episode}", "seed": seed, "success": success,
            "collisions": collisions, "spl": 0.5 if success else 0.0}  # fmt: skip


def test_mean_se_over_seeds_by_hand() -> None:
    # seed 1: 2 of 4 succeed (50%), seed 2: 3 of 4 (75%), seed 3: 4 of 4 (100%)
    rows = [_row("A", e, s, e < n) for s, n in ((1, 2), (2, 3), (3, 4)) for e in range(4)]
    mean, se = seed_se(rows, "success")
    assert mean == pytest.approx(75.0)
    assert se == pytest.approx(25.0 / math.sqrt(3))  # std(50, 75, 100; ddof=1) = 25
    assert math.isnan(mean_se([3.0])[1])  # one seed: no SE
    assert all(math.isnan(x) for x in mean_se([]))


def test_a_difference_the_paired_test_does_not_support_is_not_a_finding() -> None:
    # B beats A on 3 of 20 episodes and loses on 1: a 10-point gap in the means, within noise
    a = [_row("A", e, 0, e in (0,)) for e in range(20)]
    b = [_row("B", e, 0, e in (1, 2, 3)) for e in range(20)]
    # C has 8 fewer collisions than D on every episode, with some spread: supported
    c = [_row("C", e, s, True, collisions=e % 3) for e in range(20) for s in (0, 1)]
    d = [_row("D", e, s, True, collisions=8 + e % 2) for e in range(20) for s in (0, 1)]
    tests = pairwise({"A": a, "B": b, "C": c, "D": d}, [("A", "B"), ("C", "D")])
    by = {(t.a, t.metric): t for t in tests}
    assert by[("A", "success")].mean_b - by[("A", "success")].mean_a == pytest.approx(0.10)
    assert not by[("A", "success")].finding
    assert by[("C", "collisions")].finding and by[("C", "collisions")].n == 20
    assert not by[("C", "success")].finding  # identical: no test, no finding
    # Bonferroni over all 6 tests
    t = by[("C", "collisions")]
    assert t.p_adjusted == pytest.approx(min(1.0, 6 * t.p))


def test_pairwise_averages_seeds_within_an_episode() -> None:
    rows = {"A": [_row("A", 0, s, s == 0) for s in (0, 1, 2)] + [_row("A", 1, 0, True)],
            "B": [_row("B", 0, s, True) for s in (0, 1)] + [_row("B", 1, 0, False)]}  # fmt: skip
    (t,) = pairwise(rows, [("A", "B")], ("success",))
    # shared seeds {0, 1}: episode 0 is A 0.5 vs B 1.0, episode 1 is A 1.0 vs B 0.0
    assert t.n == 2 and t.mean_a == pytest.approx(0.75) and t.mean_b == pytest.approx(0.5)


def test_table1_has_the_equal_compute_rows() -> None:
    suite = get_suite("table1")
    rows = {c.name: c for c in suite.configs}
    assert (rows["MCTS(10)"].method, rows["MCTS(10)"].k) == ("mcts", 10)
    assert (rows["Ours(K=50)"].method, rows["Ours(K=50)"].k) == ("counterfactual", 50)
    assert "MCTS(10)" not in PAPER_TABLE1 and "Ours(K=50)" not in PAPER_TABLE1
    for a, b in suite.pairs:
        assert a in rows and b in rows
    assert ("Ours(K=50)", "MCTS(50)") in suite.pairs and ("Ours(K=10)", "MCTS(10)") in suite.pairs


def test_old_results_rows_load_and_report() -> None:
    rows = read_results(OLD_RESULTS)[:40]
    assert rows and "sim_steps_per_plan" not in rows[0]
    loaded = [EpisodeResult.from_dict(r) for r in rows]
    assert all(r.sim_steps_per_plan is None and r.collision_causes is None for r in loaded)
    assert math.isnan(sim_steps_per_plan(rows))
    text = render(get_suite("table1"), rows, [], "test", [42])
    assert "| n/a |" in text and "Why the agent collided" not in text
    assert "## Seed noise" in text and "## Pairwise findings" in text


def _collision_steps(config: MethodConfig, episodes: int, seed: int) -> list[Step]:
    """Real planner steps whose chosen action collided in the world."""
    from clients.agent.loop import ClosedLoopAgent
    from clients.eval.runner import get_planner

    planner, out = get_planner(None), []
    for ep in load_episodes("val", limit=episodes):
        agent = ClosedLoopAgent(
            scene=ep.scene, placement_seed=ep.placement_seed, target_type=ep.target_type,
            start={"x": ep.start_x, "z": ep.start_z, "rotation": ep.start_heading,
                   "horizon": ep.start_horizon},
            method=config.method, k=config.k, h=config.h, seed=seed, episode_id=ep.episode_id,
            extra={"avoid_first_collision": config.avoid_first_collision},
        )  # fmt: skip
        while not agent.done:
            request = agent.request()
            step = agent.apply(request, planner.plan(request), 0.0)
            if step.collided:
                out.append(step)
    return out


@pytest.mark.parametrize("avoid_first", [False, True])
def test_real_collisions_are_classified_by_their_definitions(avoid_first: bool) -> None:
    config = MethodConfig("k5", k=5, avoid_first_collision=avoid_first)
    steps = _collision_steps(config, episodes=4, seed=42)
    seen: dict[str, int] = dict.fromkeys(CAUSES, 0)
    for step in steps:
        resp = step.response
        cause, detail = classify_collision(resp)
        seen[cause] += 1
        chosen = resp.candidates[resp.chosen]
        assert chosen.outcome is not None
        if chosen.outcome.collisions == 0:
            assert cause == "not_predicted"  # a rollout without collisions predicted none
        if cause == "every_candidate_collided":
            assert all(c.outcome is None or c.outcome.collisions > 0 for c in resp.candidates)
        if cause == "score_preferred":
            assert detail is not None
            assert detail["chosen"]["score"] >= detail["alternative"]["score"]
            assert detail["first_severity"] in (1.0, 0.5, 0.2)
    assert seen["unsimulated"] == seen["method_preferred"] == 0
    assert seen["every_candidate_collided"] > 0
    # The planner's rule: a predicted collision of the first action is chosen only when every
    # candidate's first action collides; with the score alone, it is often preferred.
    assert (seen["score_preferred"] == 0) if avoid_first else (seen["score_preferred"] > 0)


def test_one_candidate_facing_collisions_has_no_alternative() -> None:
    # K=1: a predicted collision of the only candidate is every candidate's
    causes = [classify_collision(s.response)[0]
              for s in _collision_steps(MethodConfig("k1", k=1), episodes=3, seed=42)]  # fmt: skip
    assert causes and set(causes) <= {"every_candidate_collided", "not_predicted"}
    assert "every_candidate_collided" in causes


def test_mcts_is_classified_and_greedy_is_unsimulated() -> None:
    steps = _collision_steps(MethodConfig("m", "mcts", k=10), episodes=2, seed=42)
    for s in steps:
        assert classify_collision(s.response)[0] in set(CAUSES) - {"unsimulated"}
    greedy = _collision_steps(MethodConfig("g", "greedy", k=1), episodes=1, seed=42)
    assert greedy and {classify_collision(s.response)[0] for s in greedy} == {"unsimulated"}


def test_episode_results_record_causes_and_simulated_actions(tmp_path: Path) -> None:
    ep = load_episodes("val", limit=1)[0]
    r = run_episode(MethodConfig("k5", k=5), ep, 42)
    counts = r.collision_causes["counts"] if r.collision_causes else {}
    assert sum(counts.values()) == r.collisions
    assert r.sim_steps_per_plan is not None and 0 < r.sim_steps_per_plan <= 5 * 5
    g = run_episode(MethodConfig("g", "greedy", k=1), ep, 42)
    assert g.sim_steps_per_plan == 0.0
    # the new fields survive a JSON round trip
    assert EpisodeResult.from_dict(json.loads(json.dumps(r.to_dict()))) == r
    audit = CollisionAudit()
    assert audit.sim_steps_per_plan == 0.0
