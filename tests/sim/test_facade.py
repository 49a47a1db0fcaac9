"""The Controller's ai2thor shape, batch-versus-sequential agreement, and the gym env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import services.sim  # noqa: F401  (registers Foresight/ObjectNav-v0)
from services.common.actions import ACTION_INDEX, ACTIONS, Action
from services.sim import Controller
from services.sim.dynamics import Statics
from services.sim.rollout import candidate_uniforms, rollout_batch
from services.sim.state import state_vector
from services.sim.world import World
from tests.sim.world_factory import known_room

AGENT_KEYS = {"name", "position", "rotation", "cameraHorizon", "isStanding"}
OBJECT_KEYS = {
    "objectId",
    "objectType",
    "position",
    "rotation",
    "visible",
    "distance",
    "pickupable",
    "isPickedUp",
    "receptacle",
    "axisAlignedBoundingBox",
    "name",
    "parentReceptacles",
}
TOP_KEYS = {
    "agent",
    "objects",
    "lastActionSuccess",
    "errorMessage",
    "lastAction",
    "inventoryObjects",
    "sceneName",
    "actionReturn",
    "collided",
    "collidedObjects",
    "screenWidth",
    "screenHeight",
}


def test_metadata_has_ai2thors_keys() -> None:
    c = Controller(scene="FloorPlan1", renderImage=False)
    md = c.step(action="RotateRight").metadata
    assert set(md) >= TOP_KEYS
    assert set(md["agent"]) >= AGENT_KEYS
    assert set(md["agent"]["position"]) == {"x", "y", "z"}
    assert md["lastAction"] == "RotateRight" and md["sceneName"] == "FloorPlan1"
    pickupables = [o for o in md["objects"] if o["pickupable"]]
    assert pickupables and all(set(o) >= OBJECT_KEYS for o in md["objects"])
    for o in pickupables:
        t, x, _y, _z = o["objectId"].split("|")
        assert t == o["objectType"] and x.startswith(("+", "-"))
        assert len(o["axisAlignedBoundingBox"]["cornerPoints"]) == 8
    assert any(o["receptacle"] for o in md["objects"])


def test_images_have_ai2thors_shapes() -> None:
    c = Controller(
        scene="FloorPlan201",
        width=160,
        height=120,
        renderDepthImage=True,
        renderInstanceSegmentation=True,
    )
    e = c.step(action="RotateLeft")
    assert e.frame is not None and e.frame.shape == (120, 160, 3) and e.frame.dtype == np.uint8
    assert e.depth_frame is not None and e.depth_frame.shape == (120, 160)
    assert e.depth_frame.dtype == np.float32 and 0.1 < float(e.depth_frame.min()) < 20.0
    boxes = e.instance_detections2D
    assert boxes and all(
        0 <= b[0] <= b[2] < 160 and 0 <= b[1] <= b[3] < 120 for b in boxes.values()
    )
    assert Controller(scene="FloorPlan201", renderImage=False).last_event.frame is None


def test_get_reachable_positions_and_teleport() -> None:
    c = Controller(scene="FloorPlan301", renderImage=False)
    reach = c.step(action="GetReachablePositions").metadata["actionReturn"]
    assert len(reach) > 50 and set(reach[0]) == {"x", "y", "z"}
    p = reach[len(reach) // 2]
    e = c.step(action="TeleportFull", position=p, rotation={"x": 0, "y": 90, "z": 0}, horizon=30)
    assert e.metadata["lastActionSuccess"]
    assert e.metadata["agent"]["position"]["x"] == pytest.approx(p["x"])
    assert e.metadata["agent"]["rotation"]["y"] == 90 and e.metadata["agent"]["cameraHorizon"] == 30
    bx = c.scene.layout.bounds
    bad = c.step(action="Teleport", position={"x": bx[0] - 1.0, "y": 0.9, "z": bx[1]})
    assert bad.metadata["lastActionSuccess"] is False
    assert bad.metadata["agent"]["position"] == e.metadata["agent"]["position"]


def test_batch_rollouts_agree_exactly_with_stepping_the_facade() -> None:
    """K random sequences (with pickups and puts) from one pose: batch == one at a time."""
    scene = known_room()
    seed, k, h = 11, 24, 10
    rng = np.random.default_rng(0)
    weights = np.array([4, 1.5, 1.5, 1, 1, 2, 1.0])
    actions = rng.choice(len(ACTIONS), size=(k, h), p=weights / weights.sum())
    start = {"x": 1.7, "z": 2.5, "heading": 90.0, "horizon": 30.0}
    world0 = World(scene, **start)
    batch = rollout_batch(
        Statics.from_scene(scene),
        world0.state,
        actions,
        candidate_uniforms(seed, list(range(k)), h),
        targets=np.zeros(k, dtype=np.int64),
    )
    for i in range(k):
        w = World(scene, **start, seed=seed, stream=i)
        for t in range(h):
            a = ACTIONS[int(actions[i, t])]
            oid = "Apple|T" if a is Action.PICKUP else None
            if a is Action.PUT:
                oid = "DiningTable|T"
            r = w.apply(a, oid)
            assert batch.success[i, t] == r.success, (i, t, a)
            assert batch.severity[i, t] == r.severity
            assert tuple(batch.poses[i, t + 1]) == (w.x, w.z, w.heading, w.horizon)
            assert batch.held[i, t + 1] == (0 if w.held_id == "Apple|T" else -1)
    assert batch.grasped.any() and batch.severity.any()  # the test exercised both paths


def test_state_vector_has_twelve_documented_numbers() -> None:
    w = World(known_room(), x=1.0, z=2.0, heading=90.0, horizon=30.0)
    v = state_vector(w)
    assert v.shape == (12,)
    assert v[0] == pytest.approx(1.0) and v[2] == pytest.approx(2.0)
    assert v[3] == pytest.approx(1.0) and v[4] == pytest.approx(0.0, abs=1e-6)
    assert v[5] == pytest.approx(30 / 90) and v[6] == 0.0


def test_the_gym_env_passes_check_env_and_is_seeded() -> None:
    env = gym.make("Foresight/ObjectNav-v0", scene="FloorPlan1")
    check_env(env.unwrapped, skip_render_check=True)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    assert np.array_equal(a["state"], b["state"]) and a["goal"] == b["goal"]
    obs, reward, _terminated, _truncated, info = env.step(ACTION_INDEX[Action.MOVE_AHEAD])
    assert obs["state"].shape == (12,) and isinstance(reward, float)
    assert "lastActionSuccess" in info
