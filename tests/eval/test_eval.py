# ruff: noqa: E501
"""Evaluation harness: SPL, statistics against scipy, resumption, determinism, the report."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from scipy import stats as sps

from clients.eval.failures import classify
from clients.eval.harness import RESULTS, read_results, run_suite
from clients.eval.metrics import aggregate, spl
from clients.eval.report import cell
from clients.eval.stats import bonferroni, compare, paired_t
from clients.eval.suites import Suite, get_suite, shrink


# --- SPL ------------------------------------------------------------------------------------
def test_spl_hand_computed() -> None:
    assert spl(True, 5.0, 10.0) == pytest.approx(0.5)
    assert spl(True, 5.0, 5.0) == pytest.approx(1.0)
    assert spl(True, 5.0, 4.0) == pytest.approx(1.0)  # max(P, L): never above 1
    assert spl(False, 5.0, 5.0) == 0.0
    assert spl(True, 2.5, 7.5) == pytest.approx(1 / 3)
    assert spl(True, 0.0, 0.0) == 1.0
    assert spl(True, math.inf, 3.0) == 0.0


def test_aggregate_std_across_seeds() -> None:
    rows = [
        {"seed": 1, "success": True, "collisions": 2, "safe": False, "steps": 10, "spl": 0.5, "plan_ms": 1.0},
        {"seed": 1, "success": False, "collisions": 0, "safe": True, "steps": 100, "spl": 0.0, "plan_ms": 1.0},
        {"seed": 2, "success": True, "collisions": 4, "safe": False, "steps": 20, "spl": 1.0, "plan_ms": 1.0},
        {"seed": 2, "success": True, "collisions": 0, "safe": True, "steps": 30, "spl": 0.5, "plan_ms": 1.0},
    ]  # fmt: skip
    a = aggregate(rows)
    assert a["success"][0] == pytest.approx(75.0)  # seeds: 50 %, 100 %
    assert a["success"][1] == pytest.approx(math.sqrt(2 * 25.0**2))  # ddof=1 over the seeds
    assert a["steps"][0] == pytest.approx((10 + 25) / 2)  # successful episodes only
    assert a["collisions"][0] == pytest.approx(1.5)
    assert a["spl"][0] == pytest.approx((0.25 + 0.75) / 2)


# --- statistics ------------------------------------------------------------------------------
A = [0.61, 0.72, 0.55, 0.80, 0.67, 0.73, 0.59, 0.70]
B = [0.52, 0.60, 0.57, 0.66, 0.61, 0.62, 0.50, 0.63]


def test_paired_t_matches_scipy() -> None:
    t, p = paired_t(A, B)
    ref = sps.ttest_rel(A, B)
    assert t == pytest.approx(ref.statistic)
    assert p == pytest.approx(ref.pvalue)


def test_bonferroni() -> None:
    assert bonferroni([0.01, 0.2, 0.5]) == pytest.approx([0.03, 0.6, 1.0])
    assert bonferroni([0.004], m=5) == pytest.approx([0.02])
    assert math.isnan(bonferroni([float("nan"), 0.1])[0])


def test_compare_pairs_by_episode_and_seed() -> None:
    ref = [{"episode_id": f"e{i}", "seed": 0, "spl": b, "success": True} for i, b in enumerate(B)]
    other = [{"episode_id": f"e{i}", "seed": 0, "spl": a, "success": True} for i, a in enumerate(A)]
    other.reverse()  # order must not matter: pairs are matched by key
    tests = compare({"ref": ref, "x": other}, "ref", metrics=("spl", "success"))
    spl_test = next(t for t in tests if t.metric == "spl")
    ref_t = sps.ttest_rel(A, B)
    assert spl_test.n == len(A)
    assert spl_test.t == pytest.approx(ref_t.statistic)
    assert spl_test.p_adjusted == pytest.approx(min(1.0, ref_t.pvalue * 2))


def test_failure_rules() -> None:
    base = {"failed_moves_last10": 0, "max_pose_visits": 1, "min_geodesic_m": 0.5,
            "horizon_m": 1.25, "target_believed": True, "false_belief": False,
            "sim_mismatches": 0}  # fmt: skip
    assert classify(base) == "heuristic_limit"
    assert classify({**base, "failed_moves_last10": 5}) == "collision_deadlock"
    assert classify({**base, "max_pose_visits": 4}) == "loop"
    assert classify({**base, "target_believed": False}) == "perception_error"
    assert classify({**base, "sim_mismatches": 1}) == "simulation_mismatch"
    assert classify({**base, "min_geodesic_m": 3.0}) == "insufficient_horizon"


def test_suites() -> None:
    assert [c.name for c in get_suite("table1").configs] == [
        "Greedy CoT", "Random(K=10)", "MCTS(10)", "MCTS(50)", "Ours(K=5)", "Ours(K=10)",
        "Ours(K=20)", "Ours(K=50)", "Greedy CoT (looking)", "Ours(K=10) (looking)"]  # fmt: skip
    t1 = {c.name: c for c in get_suite("table1").configs}
    assert t1["Ours(K=10) (looking)"].proposer == "looking" and t1["Ours(K=10)"].frames is None
    t2 = {c.name: c for c in get_suite("table2").configs}
    assert not t2["Score only"].avoid_first_collision and t2["Full map"].belief == "full"
    assert t2["No collision"].w_collision == 0 and t2["No goal"].w_goal == 0
    assert t2["No consistency"].w_likelihood == 0 and t2["No exploration"].w_exploration == 0
    assert [c.k for c in get_suite("ksweep").configs] == [1, 5, 10, 20, 30]
    assert len(get_suite("grid").configs) == 144
    assert len(get_suite("sensitivity").configs) == 9
    with pytest.raises(ValueError):
        get_suite("nope")


# --- harness: resumption, determinism, report -----------------------------------------------
def _tiny() -> Suite:
    s = shrink(get_suite("table1"), k=2, h=3)
    keep = {"Greedy CoT", "Ours(K=5)"}
    return Suite(s.name, tuple(c for c in s.configs if c.name in keep), s.reference, s.paper)


def _run(out: Path, workers: int = 1):  # type: ignore[no-untyped-def]
    return run_suite(_tiny(), split="val", seeds=[42], out_dir=out, episodes=2, workers=workers,
                     progress=False, command="test")  # fmt: skip


def test_resume_and_determinism(tmp_path: Path) -> None:
    first = _run(tmp_path / "a")
    assert first.computed == 4 and first.skipped == 0
    results_file = tmp_path / "a" / RESULTS
    before = results_file.read_bytes()
    again = _run(tmp_path / "a")
    assert again.computed == 0 and again.skipped == 4
    assert results_file.read_bytes() == before  # nothing recomputed or appended

    _run(tmp_path / "b", workers=2)  # the same command elsewhere, in parallel

    def view(path: Path) -> dict[tuple[str, str, int], dict[str, object]]:
        out = {}
        for d in read_results(path / RESULTS):
            d = dict(d)
            d.pop("plan_ms")
            d.pop("stage_ms")
            out[(d["method"], d["episode_id"], d["seed"])] = d
        return out

    assert view(tmp_path / "a") == view(tmp_path / "b")

    report = (tmp_path / "a" / "report.md").read_text()
    assert "(paper 67.3(2.1))" in report  # Greedy CoT success
    assert "(paper 0.61(0.03))" in report  # Ours(K=5) SPL
    assert "paper" in report and "Episode statistics" in report and "24.3" in report
    assert "Command: `test`" in report and "numpy" in report
    assert (tmp_path / "a" / "table1-success.png").exists()


def test_cell_format() -> None:
    assert cell("success", (61.3, 2.0), (75.3, 1.8)) == "61.3(2.0) (paper 75.3(1.8))"
    assert cell("spl", (0.5, 0.01), None) == "0.50(0.01)"


def test_cli_errors() -> None:
    import argparse

    from services.cli import eval_cmd

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    eval_cmd.add_parser(sub)
    for argv in (["eval", "--suite", "nope"], ["eval", "--suite", "table1", "--seeds", "x"],
                 ["eval", "--suite", "table1", "--workers", "0"],
                 ["eval", "--suite", "table1", "--planner-url", "ftp://x"]):  # fmt: skip
        args = parser.parse_args(argv)
        assert args.func(args) == 2


def test_resuming_with_other_settings_under_the_same_names_is_refused(tmp_path: Path) -> None:
    from clients.eval.harness import ManifestMismatch

    _run(tmp_path / "a")
    other = shrink(get_suite("table1"), k=3, h=3)  # same method names, another K
    with pytest.raises(ManifestMismatch, match="other settings"):
        ours5 = tuple(c for c in other.configs if c.name == "Ours(K=5)")
        run_suite(Suite(other.name, ours5, other.reference, other.paper),
                  split="val", seeds=[42], out_dir=tmp_path / "a", episodes=2, workers=1,
                  progress=False, command="test")  # fmt: skip


def test_weight_selection_prefers_success_then_fewer_collisions() -> None:
    from clients.eval.selection import rank_configs

    grid = get_suite("grid").configs[:3]
    aggs = {
        grid[0].name: {"success": (40.0, 1.0), "collisions": (3.0, 0.1), "spl": (0.3, 0.0)},
        grid[1].name: {"success": (45.0, 1.0), "collisions": (4.0, 0.1), "spl": (0.2, 0.0)},
        grid[2].name: {"success": (45.0, 1.0), "collisions": (2.0, 0.1), "spl": (0.1, 0.0)},
    }
    assert [c.name for c in rank_configs(grid, aggs)] == [grid[2].name, grid[1].name, grid[0].name]


def test_against_a_running_planner_gives_the_in_process_results(tmp_path: Path) -> None:
    """--planner-url: the same episodes over HTTP (a 2-process rollout pool behind it) give
    exactly the in-process results: rollouts are split-invariant and seeded per candidate."""
    from services.common.background import BackgroundServer
    from services.common.settings import Settings
    from services.planner.app import create_app

    inproc = _run(tmp_path / "local")
    with BackgroundServer(create_app(Settings(local_workers=2))) as srv:
        remote = run_suite(_tiny(), split="val", seeds=[42], out_dir=tmp_path / "http",
                           episodes=2, workers=1, progress=False, command="test",
                           planner_url=srv.url)  # fmt: skip

    def view(results: list[dict[str, object]]) -> list[dict[str, object]]:
        rows = [{k: v for k, v in r.items() if k not in ("plan_ms", "stage_ms")} for r in results]
        return sorted(rows, key=lambda r: (str(r["method"]), str(r["episode_id"])))

    assert len(remote.results) == 4
    assert view(remote.results) == view(inproc.results)


def test_a_run_cut_mid_line_resumes_with_every_episode(tmp_path: Path) -> None:
    """A run killed mid-write leaves half a JSON line; the resumed run must not merge into it."""
    first = _run(tmp_path / "a")
    results_file = tmp_path / "a" / RESULTS
    lines = results_file.read_bytes().splitlines(keepends=True)
    # The last episode was being written when the run died: half its line, no newline.
    results_file.write_bytes(b"".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2])
    cut = _run(tmp_path / "a")
    assert cut.computed == 1 and cut.skipped == first.computed - 1
    keys = [(d["method"], d["episode_id"], d["seed"]) for d in read_results(results_file)]
    assert len(keys) == len(set(keys)) == first.computed  # every episode, once each
    assert results_file.read_bytes().endswith(b"\n")
    assert "missing" not in (tmp_path / "a" / "report.md").read_text()


def test_the_report_says_when_results_are_missing(tmp_path: Path) -> None:
    from clients.eval.report import render
    from clients.eval.runner import load_episodes

    full = _run(tmp_path / "a")
    eps = load_episodes("val", limit=2)
    assert "missing" not in render(_tiny(), full.results, eps, "val", [42])
    text = render(_tiny(), full.results[:-1], eps, "val", [42])
    assert f"1 of {len(full.results)} results are missing" in text


def test_a_collision_with_unseen_furniture_is_a_simulation_mismatch() -> None:
    """Perceived belief, a detector that sees nothing: the planner walks into the fixture it
    does not know; the world blocks it, and the runner counts a mismatch with an unseen one."""
    from clients.agent.loop import ClosedLoopAgent
    from clients.eval.collisions import CollisionAudit
    from clients.eval.runner import InProcessPlanner, _Diagnostics
    from services.sim.scenes import load_scene
    from tests.sim.test_known_map import SCENE, _case

    box, (x, z) = _case()
    target = load_scene(SCENE, 0).objects[0]
    lure = {  # the agent believes its goal lies straight ahead, beyond the fixture
        "object_id": f"{target.object_type}|lure",
        "object_type": target.object_type,
        "position": {"x": x, "y": 0.5, "z": box.zmax + 0.6},
    }
    counts = {}
    for mode in ("perceived", "full"):
        agent = ClosedLoopAgent(
            scene=SCENE,
            placement_seed=0,
            target_type=target.object_type,
            target_id=target.object_id,
            start={"x": x, "z": z, "rotation": 0.0, "horizon": 0.0},
            method="counterfactual",
            k=6,
            h=4,
            seed=1,
            max_steps=4,
            episode_id="unseen",
            extra={"belief": mode, "observation": {"detections": []}},
        )
        agent.memory = [lure]
        diag = _Diagnostics([(target.x, target.z)], lambda p: 0.0, 0.0)
        audit = CollisionAudit()  # its not_predicted count is the runner's sim_mismatches
        planner = InProcessPlanner()
        while not agent.done:
            request = agent.request()
            step = agent.apply(request, planner.plan(request), 0.0)
            diag(step)
            audit(step)
        mismatches = audit.counts["not_predicted"]
        counts[mode] = (agent.run.collisions, mismatches, diag.unseen_fixture_hits)
    hits, mismatches, unseen = counts["perceived"]
    assert hits >= 1 and mismatches == hits and unseen == hits, counts
    assert counts["full"][1] == 0, counts  # the full map predicts what the world does
