"""The `looking` proposer on real frames of the embedded renderer."""

from __future__ import annotations

from collections import Counter
from typing import Any

import httpx
import numpy as np
import pytest

from services.common.images import encode_depth, encode_image
from services.common.schemas.inference import ProposeRequest
from services.common.settings import Settings
from services.inference.app import create_app as create_inference_app
from services.inference.inprocess import running
from services.planner.app import create_app as create_planner_app
from services.policies.heuristic import HeuristicProposer
from services.policies.looking import BadFrame, FrameReading, LookingProposer, read_frame
from services.sim.controller import Controller

SCENE = "FloorPlan201"
# 0.4 m from the west wall's inner face (x = -4.3), facing it: one step ahead is a collision.
AT_WALL = {"x": -3.9, "z": -1.15, "rotation": 270.0, "horizon": 0.0}
# The start of FloorPlan201 turned to 150 degrees: the TeddyBear is in the left third.
TEDDY_LEFT = {"x": -0.05, "z": 0.1, "rotation": 150.0, "horizon": 0.0}


def frame_body(pose: dict[str, float], target: str, **overrides: Any) -> dict[str, Any]:
    c = Controller(
        scene=SCENE, width=160, height=120, renderImage=True, renderDepthImage=True, agentPose=pose
    )
    ev = c.last_event
    assert ev.frame is not None and ev.depth_frame is not None
    body: dict[str, Any] = {
        "state": {
            "position": {"x": pose["x"], "z": pose["z"]},
            "rotation": pose["rotation"],
            "horizon": pose["horizon"],
        },
        "goal": {"object_type": target},
        "k": 10,
        "h": 5,
        "seed": 1,
        "image_b64": encode_image(ev.frame),
        "depth_b64": encode_depth(ev.depth_frame),
    }
    body.update(overrides)
    return body


def reading(request: ProposeRequest) -> FrameReading:
    view = read_frame(request)
    assert view is not None
    return view


def firsts(proposer: HeuristicProposer, request: ProposeRequest) -> Counter[str]:
    return Counter(s.actions[0].value for s in proposer.propose_sync(request).sequences)


def test_it_turns_away_from_a_wall_the_heuristic_walks_into() -> None:
    c = Controller(scene=SCENE, width=160, height=120, agentPose=AT_WALL)
    assert c.step(action="MoveAhead").metadata["lastActionSuccess"] is False  # the wall is real
    req = ProposeRequest.model_validate(frame_body(AT_WALL, "Laptop"))
    left, centre, right = reading(req).bands()
    assert centre < 0.25 and left < 0.5 and right < 0.5  # clear metres: the wall, 0.4 m away
    assert firsts(HeuristicProposer(), req)["MoveAhead"] >= 5
    looking = firsts(LookingProposer(), req)
    assert looking["MoveAhead"] == 0
    assert looking["RotateLeft"] + looking["RotateRight"] == 10


def test_it_moves_where_there_is_room() -> None:
    # The start of FloorPlan201 facing north: several metres of clear floor.
    pose = {**TEDDY_LEFT, "rotation": 0.0}
    req = ProposeRequest.model_validate(frame_body(pose, "Laptop"))
    assert reading(req).bands()[1] > 2.0
    looking, heuristic = firsts(LookingProposer(), req), firsts(HeuristicProposer(), req)
    assert looking["MoveAhead"] > heuristic["MoveAhead"]


def test_it_turns_toward_the_target_it_sees_at_one_side() -> None:
    req = ProposeRequest.model_validate(frame_body(TEDDY_LEFT, "TeddyBear"))
    assert req.objects == []  # the heuristic does not know where it is
    seen = reading(req).target
    assert seen is not None and seen.side == "left" and seen.from_depth
    # Where the scene put it (3.29, -1.81): the median of its pixels' points is its near face.
    assert abs(seen.position[0] - 3.29) < 0.3 and abs(seen.position[2] + 1.81) < 0.3
    heuristic, looking = firsts(HeuristicProposer(), req), firsts(LookingProposer(), req)
    assert looking["RotateLeft"] >= 4
    assert looking["RotateLeft"] > heuristic["RotateLeft"]
    assert looking["RotateLeft"] > looking["RotateRight"]


def test_it_sees_the_target_without_depth_too() -> None:
    body = frame_body(TEDDY_LEFT, "TeddyBear")
    del body["depth_b64"]
    seen = reading(ProposeRequest.model_validate(body)).target
    assert seen is not None and seen.side == "left" and not seen.from_depth


def test_same_seed_same_sequences() -> None:
    body = frame_body(TEDDY_LEFT, "TeddyBear")
    p = LookingProposer()
    a = p.propose_sync(ProposeRequest.model_validate(body))
    b = p.propose_sync(ProposeRequest.model_validate(body))
    other = p.propose_sync(ProposeRequest.model_validate({**body, "seed": 2}))
    assert [s.actions for s in a.sequences] == [s.actions for s in b.sequences]
    assert [s.logprob for s in a.sequences] == [s.logprob for s in b.sequences]
    assert [s.actions for s in a.sequences] != [s.actions for s in other.sequences]
    assert a.backend == "looking"


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {
            "objects": [
                {"object_id": "Apple|1", "object_type": "Apple", "position": {"x": 2.0, "z": 0.5}}
            ],
            "goal": {"object_type": "Apple", "type": "pickup"},
        },
        {
            "history": [
                {"position": {"x": 0.0, "z": -0.25}, "rotation": 0.0, "action": "MoveAhead"},
                {"position": {"x": 0.0, "z": 0.0}, "rotation": 0.0, "action": "MoveAhead"},
            ]
        },
    ],
)
def test_without_a_frame_it_is_the_heuristic(extra: dict[str, Any]) -> None:
    body: dict[str, Any] = {
        "state": {"position": {"x": 0.0, "z": 0.0}, "rotation": 30.0},
        "goal": {"object_type": "Apple"},
        "k": 16,
        "h": 6,
        "seed": 5,
        **extra,
    }
    req = ProposeRequest.model_validate(body)
    a, b = HeuristicProposer().propose_sync(req), LookingProposer().propose_sync(req)
    assert [(s.actions, s.logprob) for s in a.sequences] == [
        (s.actions, s.logprob) for s in b.sequences
    ]


def test_malformed_depth_is_refused_with_what_is_wrong() -> None:
    body = frame_body(AT_WALL, "Laptop")
    cases = {
        "not base64 at all!": "not valid base64",
        encode_image(np.zeros((4, 4, 3), dtype=np.uint8)): "not a .npy array",
        encode_depth(np.ones((60, 80), dtype=np.float32)): "does not match the image",
    }
    for depth, message in cases.items():
        with pytest.raises(BadFrame, match=message) as err:
            read_frame(ProposeRequest.model_validate({**body, "depth_b64": depth}))
        assert err.value.field == "depth_b64"
    tiny = {"image_b64": None, "depth_b64": encode_depth(np.ones((4, 4), dtype=np.float32))}
    with pytest.raises(BadFrame, match="at least 8"):
        read_frame(ProposeRequest.model_validate({**body, **tiny}))


async def test_services_answer_a_bad_frame_with_422() -> None:
    body = frame_body(AT_WALL, "Laptop")
    bad_depth = encode_depth(np.ones((60, 80), dtype=np.float32))
    inference = create_inference_app(Settings.model_validate({"proposer_backend": "looking"}))
    async with running(inference) as client:
        ok = await client.post("/v1/propose", json=body)
        assert ok.status_code == 200 and ok.json()["backend"] == "looking"
        resp = await client.post("/v1/propose", json={**body, "depth_b64": bad_depth})
        assert resp.status_code == 422 and "does not match the image" in resp.json()["detail"]
    planner = create_planner_app(
        Settings.model_validate({"proposer": "looking", "local_workers": 0})
    )
    plan = {
        "scene": {"name": SCENE, "placement_seed": 0},
        "goal": {"object_type": "Laptop"},
        "state": body["state"],
        "observation": {"image_b64": body["image_b64"], "depth_b64": bad_depth},
        "K": 4,
        "H": 3,
    }
    async with (
        planner.router.lifespan_context(planner),
        httpx.AsyncClient(
            transport=httpx.ASGITransport(app=planner), base_url="http://planner"
        ) as client,
    ):
        resp = await client.post("/plan", json=plan)
        assert resp.status_code == 422, resp.text
        err = resp.json()
        assert err["errors"][0]["loc"] == ["body", "observation", "depth_b64"]
        assert "does not match the image" in err["errors"][0]["msg"]
        plan["observation"]["depth_b64"] = body["depth_b64"]
        good = await client.post("/plan", json=plan)
        assert good.status_code == 200, good.text
        assert good.json()["action"] != "MoveAhead"  # it sees the wall, 0.4 m ahead
