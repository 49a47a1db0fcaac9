"""What the core hands the viewer, and the frames made of it."""

from __future__ import annotations

import base64
import json
from collections.abc import AsyncIterator
from typing import Any

import httpx
import pytest

from services.common.schemas.plan import PlanResponse
from services.common.settings import Settings
from services.inference.app import create_app as create_inference_app
from services.inference.inprocess import BASE_URL, running
from services.planner.core import Planner, embedded_planner
from services.planner.executors.local import LocalExecutor
from services.planner.remote import HttpProposer
from services.planner.viewer.frames import FRAME_VERSION
from services.planner.viewer.hub import ViewerHub
from tests.planner.factories import plan_request


def _watched(**planner_args: Any) -> tuple[Planner, ViewerHub]:
    hub = ViewerHub(ring=16)
    planner = embedded_planner(LocalExecutor(workers=0))
    planner.observer = hub
    for k, v in planner_args.items():
        setattr(planner, k, v)
    return planner, hub


def _frame(hub: ViewerHub) -> dict[str, Any]:
    frames, _ = hub.since(0)
    frame: dict[str, Any] = json.loads(frames[-1].data())
    return frame


def _check_paths(frame: dict[str, Any], resp: PlanResponse, h: int) -> None:
    """Every simulated candidate's path starts at the agent, has H+1 poses and ends where the
    response's own summary of that rollout says; its collisions are the summary's count."""
    assert len(frame["candidates"]) == len(resp.candidates)
    for drawn, c in zip(frame["candidates"], resp.candidates, strict=True):
        assert drawn["actions"] == [a.value for a in c.actions]
        if c.outcome is None:
            assert drawn["path"] is None and drawn["score"] is None
            continue
        path = drawn["path"]
        assert len(path) == h + 1
        assert path[0][:2] == [frame["agent"]["x"], frame["agent"]["z"]]
        end = c.outcome.final_pose
        assert path[-1][0] == pytest.approx(end[0], abs=1e-3)
        assert path[-1][1] == pytest.approx(end[1], abs=1e-3)
        assert len(drawn["hits"]) == c.outcome.collisions
        assert drawn["score"] == pytest.approx(c.score, abs=1e-4)


async def test_watching_does_not_change_the_plan() -> None:
    plain = embedded_planner(LocalExecutor(workers=0))
    watched, hub = _watched()
    for seed in range(4):
        a = await plain.plan(plan_request(seed=seed))
        b = await watched.plan(plan_request(seed=seed))
        assert a.model_dump(exclude={"timing"}) == b.model_dump(exclude={"timing"})
    assert hub.last_seq == 4


async def test_a_frame_draws_each_candidates_simulated_path() -> None:
    planner, hub = _watched()
    resp = await planner.plan(plan_request(K=8, H=4, episode_id="paths"))
    frame = _frame(hub)
    assert frame["v"] == FRAME_VERSION and frame["episode"] == "paths" and frame["step"] == 0
    assert frame["chosen"] == resp.chosen and frame["action"] == resp.action.value
    assert set(frame["timing"]) == set(resp.timing.model_dump())
    _check_paths(frame, resp, 4)
    drawn = sum(c["path"] is not None for c in frame["candidates"])
    assert drawn == sum(c.simulated for c in resp.candidates) > 0


async def test_mcts_frames_cover_all_five_waves() -> None:
    planner, hub = _watched()
    resp = await planner.plan(plan_request(method="mcts", K=50, H=5))
    frame = _frame(hub)
    assert len(frame["candidates"]) == 50
    _check_paths(frame, resp, 5)
    assert all(c["path"] is not None for c in frame["candidates"] if c["simulated"])


async def test_unsimulated_candidates_have_no_path() -> None:
    planner, hub = _watched()
    await planner.plan(plan_request(method="random"))
    frame = _frame(hub)
    assert frame["candidates"] and all(c["path"] is None for c in frame["candidates"])
    assert frame["rollouts"] == 0


@pytest.fixture
async def inference_http() -> AsyncIterator[httpx.AsyncClient]:
    async with running(create_inference_app(Settings.model_validate({}))) as client:
        yield client


async def test_a_streamed_plans_paths_are_drawn_too(inference_http: httpx.AsyncClient) -> None:
    """A remote proposer streams its actions into the rollouts: the viewer sees those too."""
    proposer = HttpProposer(BASE_URL, timeout_s=5.0, client=inference_http)
    planner, hub = _watched(proposer=proposer, stream=True)
    resp = await planner.plan(plan_request(K=6, H=4))
    assert resp.rollouts > 0
    _check_paths(_frame(hub), resp, 4)


async def test_a_frame_carries_no_image_and_the_believed_goal() -> None:
    planner, hub = _watched()
    image = base64.b64encode(b"\x89PNG-not-really-" * 40).decode()
    seen = {"object_type": "TeddyBear", "score": 0.9, "position": {"x": 5.0, "y": 0.5, "z": 4.5}}
    req = plan_request(
        observation={"image_b64": image, "detections": [seen]},
        goal={"object_type": "TeddyBear", "text": "find the bear"},
    )
    resp = await planner.plan(req)
    raw = hub.since(0)[0][-1].data()
    assert image.encode() not in raw and b"image" not in raw
    frame = json.loads(raw)
    (bear,) = [o for o in resp.belief if o.object_type == "TeddyBear"]
    assert frame["goal"]["believed"] == {"object_id": bear.object_id, "x": 5.0, "z": 4.5}
    assert frame["goal"]["text"] == "find the bear"
    assert {o["object_id"] for o in frame["objects"]} == {o.object_id for o in resp.belief}
