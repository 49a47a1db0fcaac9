"""Simulating in the map the agent knows: the walls plus the fixtures it has seen."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from services.common.schemas.rollout import Belief, CandidateSpec
from services.sim.physics import first_blocker
from services.sim.scene import AGENT_RADIUS_M, WALL_TYPE, Box
from services.sim.scenes import load_layout
from services.sim.simulate import RolloutSimulator, known_layout

SCENE = "FloorPlan201"
AHEAD = [CandidateSpec(index=0, actions=["MoveAhead"] * 4)]


def _approach(box: Box) -> tuple[float, float] | None:
    """A free start 0.45 m south of the box's south face, facing it (heading 0, +z)."""
    x, z = (box.xmin + box.xmax) / 2, box.zmin - AGENT_RADIUS_M - 0.45
    full = load_layout(SCENE)
    walls = full.known(frozenset())
    if first_blocker(np.array([[x, z]]), full.blocking_array, AGENT_RADIUS_M)[0] >= 0:
        return None
    # Nothing else is in the way in the walls-only map (the walk must be free there).
    for step in range(1, 5):
        p = np.array([[x, z + 0.25 * step]])
        if first_blocker(p, walls.blocking_array, AGENT_RADIUS_M)[0] >= 0:
            return None
    return x, z


def _case() -> tuple[Box, tuple[float, float]]:
    for b in load_layout(SCENE).fixtures:
        start = _approach(b)
        if start is not None:
            return b, start
    pytest.fail("no fixture of the scene has a free southern approach")


def _belief(
    start: tuple[float, float], known: list[str] | None, goal_xz: tuple[float, float] | None = None
) -> Belief:
    goal: dict[str, Any] = {}
    if goal_xz is not None:
        goal = {
            "objects": [
                {
                    "object_id": "TeddyBear|1",
                    "object_type": "TeddyBear",
                    "position": {"x": goal_xz[0], "y": 0.5, "z": goal_xz[1]},
                }
            ],
            "goal_object_id": "TeddyBear|1",
        }
    return Belief.model_validate(
        {
            "scene": {"name": SCENE},
            "agent": {"position": {"x": start[0], "y": 0.9, "z": start[1]}, "rotation": 0.0},
            "goal": {"object_type": "TeddyBear"},
            "known_fixtures": known,
            **goal,
        }
    )


def test_an_unseen_fixture_does_not_block_a_seen_one_does() -> None:
    box, start = _case()
    sim = RolloutSimulator()
    full = sim.simulate(_belief(start, None), AHEAD, seed=1)[0]
    blind = sim.simulate(_belief(start, []), AHEAD, seed=1)[0]
    seen = sim.simulate(_belief(start, [box.object_id]), AHEAD, seed=1)[0]
    assert [c.object_id for c in full.collisions][:1] == [box.object_id]
    assert blind.collisions == [] and all(blind.action_success)
    # Collisions index the known map's boxes: the id is the fixture's, not a shifted one.
    assert seen.collisions and {c.object_id for c in seen.collisions} == {box.object_id}
    assert seen.collisions[0].object_type == box.object_type
    assert seen.poses == full.poses


def test_knowing_every_fixture_is_the_full_layout() -> None:
    layout = load_layout(SCENE)
    every = sorted(layout.fixture_ids)
    everything = _belief((0.0, 0.0), every)
    assert known_layout(everything).boxes == layout.boxes
    assert known_layout(_belief((0.0, 0.0), [])).boxes == tuple(
        b for b in layout.boxes if b.object_type == WALL_TYPE
    )
    _, start = _case()
    cands = [
        CandidateSpec(index=i, actions=a)
        for i, a in enumerate([["MoveAhead"] * 5, ["RotateLeft", "MoveAhead", "MoveAhead"]])
    ]
    a = _belief(start, None, (3.0, 4.2))
    b = _belief(start, every, (3.0, 4.2))
    assert RolloutSimulator().simulate(a, cands, 4) == RolloutSimulator().simulate(b, cands, 4)


def test_the_distance_field_is_computed_on_the_known_map_and_cached_per_map() -> None:
    box, start = _case()
    goal_xz = ((box.xmin + box.xmax) / 2, box.zmax + 0.6)  # just beyond the fixture
    blind = _belief(start, [], goal_xz)
    seen = _belief(start, [box.object_id], goal_xz)
    here = np.array([[start[0], start[1]]])
    warmed = RolloutSimulator()
    d_blind = warmed.goal_distances(blind, here)
    d_seen = warmed.goal_distances(seen, here)
    assert d_blind is not None and d_seen is not None
    # Unseen, the fixture is not in the way: the straight line; seen, the path goes round.
    assert float(d_seen[0]) > float(d_blind[0]) + 0.2
    assert (warmed.field_misses, warmed.field_hits) == (2, 0)
    fresh = RolloutSimulator().simulate(seen, AHEAD, 2)
    assert warmed.simulate(seen, AHEAD, 2) == fresh
    assert warmed.field_hits >= 1
