"""The evaluation episode set: its rules, its statistics and its command."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np
import pytest

from services.cli import episodes_cmd
from services.common.categories import CATEGORY_TO_TYPE
from services.sim import episodes as ep_mod
from services.sim.episodes import (
    Episode,
    build_episodes,
    count_obstacles,
    episode_stats,
    read_jsonl,
    write_jsonl,
)
from services.sim.layouts import ALL_SCENES
from services.sim.paths import shortest_action_count, shortest_path_length_m
from services.sim.physics import first_blocker
from services.sim.scene import AGENT_RADIUS_M, Box, SceneLayout
from services.sim.scenes import load_scene

SMALL = ("FloorPlan1", "FloorPlan201", "FloorPlan301", "FloorPlan401")


@pytest.fixture(scope="module")
def small() -> list[Episode]:
    return build_episodes(0, scenes=SMALL, n_episodes=12, n_validation=4)


@pytest.fixture(scope="module")
def full() -> list[Episode]:
    return build_episodes(0)


def test_small_set_is_deterministic(small: list[Episode]) -> None:
    again = ep_mod._build.__wrapped__(0, SMALL, 12, 4)
    assert list(again) == small
    other = ep_mod._build.__wrapped__(1, SMALL, 12, 4)
    assert list(other) != small


def test_each_episode_is_valid_and_its_numbers_recompute(small: list[Episode]) -> None:
    assert [e.split for e in small] == ["validation"] * 4 + ["test"] * 8
    assert len({e.episode_id for e in small}) == 12
    for e in small:
        assert re.fullmatch(r"(val|test)-\d{3}-FloorPlan\d+-s[0-4]-[A-Za-z]+", e.episode_id)
        scene = load_scene(e.scene, e.placement_seed)
        target = scene.object(e.target_id)
        assert target.object_type == e.target_type
        assert e.target_position == (target.x, target.y, target.z)
        start = np.array([[e.start_x, e.start_z]])
        assert first_blocker(start, scene.layout.blocking_array, AGENT_RADIUS_M)[0] == -1
        assert e.start_heading % 15 == 0 and 0 <= e.start_heading < 360
        assert e.start_horizon == 0
        goal = (target.x, target.z)
        assert e.euclidean_m == pytest.approx(
            np.hypot(e.start_x - goal[0], e.start_z - goal[1]), abs=1e-3
        )
        assert e.euclidean_m > 0.5
        n = shortest_action_count(scene.layout, start[0], e.start_heading, goal)
        assert n == e.optimal_actions and n > 0
        geo = shortest_path_length_m(scene.layout, start[0], goal)
        assert e.geodesic_m == pytest.approx(geo, abs=1e-3)
        assert e.geodesic_m >= e.euclidean_m - 0.5 - 0.05
        assert e.obstacles >= 0


def test_jsonl_round_trip(small: list[Episode], tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    write_jsonl(path, small)
    lines = path.read_text().splitlines()
    assert len(lines) == 12
    assert json.loads(lines[0])["episode_id"] == small[0].episode_id
    assert read_jsonl(path) == small


def test_count_obstacles_uses_half_a_metre_and_skips_walls() -> None:
    boxes = (
        Box("Wall|a", "Wall", -0.1, -0.1, 5.1, 0.0, 0.0, 2.6, 1.0),
        Box("Near|a", "Chair", 1.0, 0.9, 1.4, 1.3, 0.0, 0.9, 0.5),  # 0.4 m from the route
        Box("Far|a", "Chair", 3.0, 1.6, 3.4, 2.0, 0.0, 0.9, 0.5),  # 0.6 m from the route
        Box("Goal|a", "DiningTable", 4.6, 0.0, 5.0, 1.0, 0.0, 0.75, 0.5, True),
    )
    layout = SceneLayout("t", "Kitchen", (0.0, 0.0, 5.0, 5.0), 2.6, boxes)
    route = np.array([[0.0, 0.5], [4.4, 0.5]])  # the gap to Near is between the vertices
    assert count_obstacles(layout, route) == 2
    assert count_obstacles(layout, route, exclude=["Goal|a"]) == 1


def test_full_set_splits_scenes_seeds_and_categories(full: list[Episode]) -> None:
    assert len(full) == 200
    assert sum(e.split == "validation" for e in full) == 50
    assert sum(e.split == "test" for e in full) == 150
    assert {e.scene for e in full} == set(ALL_SCENES)
    for name in ALL_SCENES:
        seeds = {e.placement_seed for e in full if e.scene == name}
        assert seeds == {0, 1, 2, 3, 4}
    assert {e.target_type for e in full} == set(CATEGORY_TO_TYPE.values())
    assert len({e.episode_id for e in full}) == 200


def test_full_set_statistics_are_near_the_papers(full: list[Episode]) -> None:
    stats = episode_stats(full)
    assert stats["count"] == 200
    assert stats["splits"] == {"validation": 50, "test": 150}
    assert sum(stats["categories"].values()) == 200
    # The rule aims the optimal length at the paper's distribution; distances and obstacles are
    # whatever the rooms give (reported, not asserted against the paper).
    assert 20.0 <= stats["optimal_actions"]["mean"] <= 28.0
    assert stats["optimal_actions"]["std"] >= 7.0
    assert stats["target_distance_m"]["mean"] > 2.5
    assert stats["obstacles"]["mean"] > 1.0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="foresight")
    episodes_cmd.add_parser(parser.add_subparsers())
    return parser


def test_cli_writes_jsonl_and_prints_ours_beside_the_paper(
    full: list[Episode], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ep.jsonl"
    args = _parser().parse_args(["episodes", "--out", str(out)])
    assert args.func(args) == 0
    assert read_jsonl(out) == full
    text = capsys.readouterr().out
    assert "24.3 ± 12.7" in text and "4.2 ± 2.1" in text and "5.7 ± 2.3" in text
    assert re.search(r"validation\s+50", text) and re.search(r"test\s+150", text)
    assert re.search(r"LivingRoom\s+\d+", text) and re.search(r"teddy bear\s+\d+", text)


def test_cli_bad_output_path_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = _parser().parse_args(["episodes", "--out", str(tmp_path / "missing" / "ep.jsonl")])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and "Traceback" not in err


def test_cli_requires_out() -> None:
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["episodes"])
    assert exc.value.code == 2
