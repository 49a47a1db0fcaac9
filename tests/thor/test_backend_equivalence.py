"""The ai2thor backend through foresight-thor gives the embedded backend's Trajectories exactly."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from tests.thor.conftest import NO_AI2THOR

pytest.importorskip("ai2thor.controller", reason=NO_AI2THOR)

from services.common.actions import Action
from services.common.schemas.rollout import Belief, CandidateSpec
from services.common.settings import Settings
from services.sim.backends.thor_backend import ThorBackend
from services.sim.controller import Controller
from services.sim.scenes import load_scene
from services.sim.simulate import RolloutSimulator

pytestmark = pytest.mark.thor

SCENE = "FloorPlan1"


@pytest.fixture(scope="module")
def backend() -> Iterator[ThorBackend]:
    b = ThorBackend(Settings.model_validate({"thor_executable": None, "thor_platform": None}))
    yield b
    b.close()


def _belief(goal_index: int | None, held: bool, near: bool) -> Belief:
    scene = load_scene(SCENE, 0)
    objects = scene.objects[:5]
    goal = objects[goal_index or 0]
    c = Controller(scene=SCENE, renderImage=False)
    x, z, heading = c.world.x, c.world.z, 0.0
    if near:  # stand at the free point nearest the goal, facing it, so grasps happen
        reach = c.reachable_positions(seed_xz=(x, z))
        best = reach[int(np.argmin(np.hypot(reach[:, 0] - goal.x, reach[:, 1] - goal.z)))]
        x, z = float(best[0]), float(best[1])
        heading = float(np.rad2deg(np.arctan2(goal.x - x, goal.z - z))) % 360.0
    return Belief.model_validate(
        {
            "scene": {"name": SCENE, "placement_seed": 0},
            "agent": {
                "position": {"x": x, "y": 0.9, "z": z},
                "rotation": heading,
                "horizon": 30.0,
                "held_object": goal.object_id if held else None,
            },
            "objects": [
                {
                    "object_id": o.object_id,
                    "object_type": o.object_type,
                    "position": {"x": o.x, "y": o.y, "z": o.z},
                }
                for o in objects
            ],
            "goal": {"type": "pickup", "object_type": goal.object_type},
            "goal_object_id": None if goal_index is None else goal.object_id,
        }
    )


def _candidates(k: int, h: int, seed: int) -> list[CandidateSpec]:
    rng = np.random.default_rng(seed)
    acts = list(Action)
    weights = np.array([3.0 if a is Action.PICKUP else 1.0 for a in acts])
    p = weights / weights.sum()
    return [
        CandidateSpec(index=i, actions=[acts[j] for j in rng.choice(len(acts), h, p=p)])
        for i in range(k)
    ]


@pytest.mark.parametrize(
    ("goal_index", "held", "near"),
    [(0, False, True), (1, True, True), (None, True, False), (2, False, False)],
)
def test_same_trajectories_as_the_embedded_backend(
    backend: ThorBackend, goal_index: int | None, held: bool, near: bool
) -> None:
    belief = _belief(goal_index, held, near)
    candidates = _candidates(6, 20, seed=7)
    expected = RolloutSimulator().simulate(belief, candidates, seed=42)
    got = backend.simulate(belief, candidates, seed=42)
    assert backend.embedded
    assert got == expected


def test_the_equivalence_is_not_vacuous(backend: ThorBackend) -> None:
    """The beliefs above do exercise collisions, grasps and drops."""
    runs = [
        t
        for args in [(0, False, True), (1, True, True)]
        for t in backend.simulate(_belief(*args), _candidates(6, 20, seed=7), seed=42)
    ]
    assert any(t.grasps for t in runs) and any(t.drops for t in runs)
    assert any(t.collisions for t in runs) and any(t.goal_distance_m for t in runs)


def test_a_dead_controller_is_recreated(backend: ThorBackend) -> None:
    belief = _belief(0, False, True)
    candidates = _candidates(2, 5, seed=3)
    expected = RolloutSimulator().simulate(belief, candidates, seed=1)
    backend.simulate(belief, candidates, seed=1)
    backend._controller.server.unity_proc.kill()  # the player dies under the backend
    backend._controller.server.unity_proc.wait()
    assert backend.simulate(belief, candidates, seed=1) == expected
