"""The planner's map: fixtures seen so far travel in the memory, and 'perceived' simulates in it."""

from __future__ import annotations

from typing import Any

import httpx
import pytest

from services.common.schemas.plan import PlanRequest, PlanResponse
from services.planner.core import embedded_planner
from services.planner.errors import PlanError
from services.planner.executors.local import LocalExecutor
from services.sim.scenes import load_layout
from tests.planner.factories import plan_body

SCENE = "FloorPlan201"
FIXTURES = load_layout(SCENE).fixture_ids


def _plan(**overrides: Any) -> PlanResponse:
    planner = embedded_planner(LocalExecutor(workers=0))
    return _run(planner.plan(PlanRequest.model_validate(plan_body(**overrides))))


def _run(coro: Any) -> Any:
    import asyncio

    return asyncio.run(coro)


def _fixtures(resp: PlanResponse) -> set[str]:
    return {b.object_id for b in resp.belief if b.object_id in FIXTURES}


def test_seen_fixtures_are_kept_across_steps_even_when_out_of_view() -> None:
    looking = _plan(state={"position": {"x": 0.0, "y": 0.9, "z": 0.0}, "rotation": 0.0})
    seen = _fixtures(looking)
    assert seen, "the oracle should see some furniture of the room from its centre"
    assert all(b.object_type != "Wall" for b in looking.belief)
    memory = [b.model_dump() for b in looking.belief]
    # Next step, looking at the floor right in front: nothing new, nothing forgotten.
    later = _plan(
        state={"position": {"x": 0.0, "y": 0.9, "z": 0.0}, "rotation": 180.0, "horizon": 60.0},
        memory=memory,
        seed=4,
    )
    assert _fixtures(later) >= seen
    # The movable objects are still merged on their own: no fixture became an object.
    assert len(later.belief) == len({b.object_id for b in later.belief})


def test_an_unknown_fixture_id_in_memory_is_refused() -> None:
    bogus = {
        "object_id": "Sofa|+09.00|+00.42|+09.00",
        "object_type": "Sofa",
        "position": {"x": 0.0, "y": 0.4, "z": 0.0},
    }
    with pytest.raises(PlanError) as err:
        _plan(memory=[bogus])
    assert err.value.field == "memory.0.object_id"
    # A real fixture id under another type is refused too.
    real = sorted(FIXTURES)[0]
    wrong = {**bogus, "object_id": real, "object_type": "Toilet"}
    if real.split("|")[0] != "Toilet":
        with pytest.raises(PlanError):
            _plan(memory=[wrong])


async def test_an_unknown_fixture_id_over_http_is_422(http: httpx.AsyncClient) -> None:
    body = plan_body(
        memory=[
            {
                "object_id": "Bed|+01.00|+00.30|+01.00",
                "object_type": "Bed",
                "position": {"x": 1.0, "y": 0.3, "z": 1.0},
            }
        ]
    )
    r = await http.post("/plan", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["errors"][0]["loc"] == ["body", "memory", "0", "object_id"]


def test_a_furniture_detection_is_a_sighting_of_the_nearest_fixture_of_its_type() -> None:
    layout = load_layout(SCENE)
    box = layout.fixtures[0]
    cx, cy, cz = box.center
    det = {"object_type": box.object_type, "score": 0.9, "position": {"x": cx, "y": cy, "z": cz}}
    far = {**det, "position": {"x": box.xmax + 1.5, "y": cy, "z": cz}}
    near = _plan(observation={"detections": [det]})
    assert _fixtures(near) == {box.object_id}
    assert _fixtures(_plan(observation={"detections": [far]})) <= FIXTURES - {box.object_id}


def test_full_sends_no_map_perceived_sends_the_known_fixtures() -> None:
    from services.planner.belief import build_belief

    full = PlanRequest.model_validate(plan_body(belief="full"))
    assert build_belief(full, [], {"x"}).known_fixtures is None
    perceived = PlanRequest.model_validate(plan_body())
    assert perceived.belief == "perceived"
    assert build_belief(perceived, [], {"b", "a"}).known_fixtures == ["a", "b"]


def test_perceived_walks_into_unseen_furniture_until_it_is_in_memory() -> None:
    from tests.sim.test_known_map import _case

    box, (x, z) = _case()
    state = {"position": {"x": x, "y": 0.9, "z": z}, "rotation": 0.0}
    entry = {
        "object_id": box.object_id,
        "object_type": box.object_type,
        "position": {"x": box.center[0], "y": box.center[1], "z": box.center[2]},
    }
    blind_obs = {"detections": []}  # the agent's detector saw nothing this step
    kw: dict[str, Any] = {"state": state, "observation": blind_obs, "K": 8, "H": 4}

    def hits(resp: PlanResponse) -> int:
        return sum(c.outcome.collisions for c in resp.candidates if c.outcome is not None)

    blind = _plan(**kw)
    seen = _plan(**kw, memory=[entry])
    full = _plan(**kw, belief="full")
    assert hits(blind) == 0 < hits(seen)
    assert [c.outcome for c in seen.candidates] == [c.outcome for c in full.candidates]
    assert _fixtures(seen) == {box.object_id} and _fixtures(blind) == set()


def test_a_failed_move_makes_the_fixture_it_ran_into_known() -> None:
    from services.common.schemas.base import AgentPose, HistoryStep
    from services.planner.belief import bumped_fixtures

    layout = load_layout("FloorPlan1")
    def clear_in_front(b: Any) -> bool:  # no other fixture near the spot in front of b
        x, z = (b.xmin + b.xmax) / 2, b.zmin - 0.3
        return all(
            o is b or max(o.xmin - x, 0, x - o.xmax) + max(o.zmin - z, 0, z - o.zmax) > 0.8
            for o in layout.fixtures
        )

    box = next(b for b in layout.fixtures if b.xmax - b.xmin > 0.4 and clear_in_front(b))
    # Stand 0.3 m in front of the fixture's -z face, facing it (+z): one step ahead is inside.
    x, z = (box.xmin + box.xmax) / 2, box.zmin - 0.3
    pose = {"position": {"x": x, "y": 0.9, "z": z}, "rotation": 0.0, "horizon": 0.0}
    here = AgentPose.model_validate(pose)
    step = {"position": pose["position"], "rotation": 0.0}
    bump = HistoryStep.model_validate({**step, "action": "MoveAhead"})
    assert bumped_fixtures(layout, [bump], here) == {box.object_id}
    # The same move that did move the agent says nothing; nor does a turn that failed nothing.
    moved = AgentPose.model_validate({**pose, "position": {"x": x, "y": 0.9, "z": z + 0.25}})
    assert bumped_fixtures(layout, [bump], moved) == set()
    turn = HistoryStep.model_validate({**step, "action": "RotateLeft"})
    assert bumped_fixtures(layout, [turn], here) == set()
    # Facing away from it (-z), nothing of the layout's fixtures is one step ahead.
    away = HistoryStep.model_validate({**step, "rotation": 180.0, "action": "MoveAhead"})
    assert box.object_id not in bumped_fixtures(layout, [away], here)
