"""The planning core's own rules, each as documented: belief merging, negative evidence and
forgetting, the choice of the believed goal, the heuristic's reading of its history, the
oracle's noise model, and the estimated actions to the goal."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from services.common.schemas.base import AgentPose, BelievedObject
from services.common.schemas.inference import ProposeRequest
from services.planner.belief import (
    FORGET_BELOW,
    MERGE_RADIUS_M,
    NEGATIVE_EVIDENCE,
    in_view,
    merge,
)
from services.policies.goal import DISTANCE_PENALTY_PER_M, choose_goal
from services.policies.heuristic import HeuristicProposer
from services.policies.oracle import DETECTION_RANGE_M, OracleDetector, miss_probability
from services.sim.cost_to_go import PLAN_RADIUS_M, actions_to_goal
from services.sim.paths import geodesic_field
from services.sim.scenes import load_layout, load_scene

POSE = AgentPose.model_validate({"position": {"x": 0.0, "y": 0.9, "z": 0.0}, "rotation": 0.0})


def _obj(oid: str, x: float, z: float, conf: float = 1.0, kind: str = "Apple") -> BelievedObject:
    return BelievedObject.model_validate(
        {
            "object_id": oid,
            "object_type": kind,
            "position": {"x": x, "y": 0.9, "z": z},
            "confidence": conf,
        }
    )


# -- belief -------------------------------------------------------------------------------


def test_a_sighting_replaces_a_remembered_object_of_its_type_nearby() -> None:
    remembered = [_obj("Apple|old", 3.0, 3.0), _obj("Cup|1", 3.1, 3.1, kind="Cup")]
    near = _obj("Apple|det", 3.0 + MERGE_RADIUS_M * 0.8, 3.0, conf=0.7)
    merged = merge(remembered, [near])
    assert [o.object_id for o in merged] == ["Apple|det", "Cup|1"]  # a Cup is not an Apple
    far = _obj("Apple|det2", 3.0 + MERGE_RADIUS_M * 1.2, 3.0)
    assert {o.object_id for o in merge(remembered, [far])} == {"Apple|det2", "Apple|old", "Cup|1"}


def test_an_object_that_should_be_in_view_but_is_not_seen_fades_then_is_forgotten() -> None:
    ahead = _obj("Apple|1", 0.0, 1.0, conf=1.0)  # 1 m straight ahead, level
    assert in_view(POSE, ahead)
    conf = 1.0
    memory = [ahead]
    steps = 0
    while memory:
        memory = merge(memory, [], POSE)
        steps += 1
        if memory:
            conf *= 1.0 - NEGATIVE_EVIDENCE
            assert memory[0].confidence == pytest.approx(conf)
    # 0.7^5 = 0.168 survives, 0.7^6 = 0.118 < 0.15 is forgotten: six missed sightings.
    assert steps == 1 + math.floor(math.log(FORGET_BELOW) / math.log(1 - NEGATIVE_EVIDENCE))
    behind = _obj("Apple|2", 0.0, -1.0)
    assert merge([behind], [], POSE)[0].confidence == 1.0  # out of view: no evidence


def test_another_type_seen_in_view_is_not_evidence_for_the_remembered_one() -> None:
    ahead = _obj("Apple|1", 0.0, 1.0)
    cup = _obj("Cup|1", 0.3, 1.0, kind="Cup")
    merged = merge([ahead], [cup], POSE)
    assert [o.confidence for o in merged if o.object_type == "Apple"] == [0.7]


def test_the_goal_is_the_most_confident_less_a_penalty_per_metre() -> None:
    near_doubtful = _obj("Apple|a", 0.0, 1.0, conf=0.6)
    far_sure = _obj("Apple|b", 0.0, 5.0, conf=0.9)
    # 0.9 - 0.05 x 5 = 0.65 > 0.6 - 0.05 x 1 = 0.55: the far, surer one.
    assert choose_goal([near_doubtful, far_sure], "Apple", POSE) is far_sure
    farther = _obj("Apple|c", 0.0, 8.0, conf=0.9)  # 0.9 - 0.4 = 0.5 < 0.55
    assert choose_goal([near_doubtful, farther], "Apple", POSE) is near_doubtful
    assert DISTANCE_PENALTY_PER_M == 0.05
    assert choose_goal([near_doubtful], "Cup", POSE) is None


# -- the heuristic proposer ---------------------------------------------------------------


def _propose(**kw: Any) -> list[list[str]]:
    body: dict[str, Any] = {
        "state": {"position": {"x": 2.0, "y": 0.9, "z": 2.0}, "rotation": 0.0},
        "goal": {"object_type": "Apple"},
        "objects": [
            {"object_id": "Apple|1", "object_type": "Apple", "position": {"x": 2.0, "z": 4.0}}
        ],
        "k": 40,
        "h": 3,
        "seed": 5,
    }
    body.update(kw)
    resp = HeuristicProposer().propose_sync(ProposeRequest.model_validate(body))
    return [[a.value for a in s.actions] for s in resp.sequences]


def test_the_heuristic_heads_for_a_believed_goal_ahead() -> None:
    firsts = [s[0] for s in _propose()]
    assert firsts.count("MoveAhead") > len(firsts) * 0.6


def test_the_heuristic_does_not_repeat_a_move_the_history_says_failed() -> None:
    # The agent tried MoveAhead from here facing the goal, and did not move: a bump.
    bumped = [{"position": {"x": 2.0, "z": 2.0}, "rotation": 0.0, "action": "MoveAhead"}]
    fresh = [s[0] for s in _propose()]
    after = [s[0] for s in _propose(history=bumped)]
    assert after.count("MoveAhead") < fresh.count("MoveAhead") / 3
    assert after.count("RotateLeft") + after.count("RotateRight") > len(after) / 2


def test_the_heuristic_explores_without_a_believed_goal() -> None:
    seqs = _propose(objects=[])
    assert len({tuple(s) for s in seqs}) > 5  # varied, not one fixed plan
    assert "PickupObject" not in {a for s in seqs for a in s}


# -- the oracle's noise model ----------------------------------------------------------------


def _facing_an_object(scene_name: str) -> AgentPose:
    from tests.planner.factories import easy_start

    _, start = easy_start(scene_name)
    return AgentPose.model_validate(
        {"position": {"x": start["x"], "y": 0.9, "z": start["z"]}, "rotation": start["rotation"]}
    )


def test_the_oracle_misses_more_and_errs_more_with_distance() -> None:
    assert miss_probability(np.array(0.0)) == pytest.approx(0.05)
    assert miss_probability(np.array(2.0)) == pytest.approx(0.35)
    assert miss_probability(np.array(10.0)) == pytest.approx(0.9)  # capped
    scene = load_scene("FloorPlan201", 0)
    oracle, exact = OracleDetector(), OracleDetector(noise=False)
    pose = _facing_an_object("FloorPlan201")
    truth = {d.object_id: d for d in exact.observe(scene, pose, seed=0)}
    assert truth, "the exact oracle sees something from this pose"
    errors: dict[str, list[float]] = {}
    seen = {oid: 0 for oid in truth}
    n = 400
    for seed in range(n):
        for d in oracle.observe(scene, pose, seed):
            if d.object_id in truth:
                t = truth[d.object_id]
                assert t.position is not None and d.position is not None
                errors.setdefault(d.object_id, []).append(d.position.x - t.position.x)
                seen[d.object_id] += 1
    for oid, t in truth.items():
        assert t.position is not None
        dist = math.hypot(t.position.x - pose.position.x, t.position.z - pose.position.z)
        assert dist <= DETECTION_RANGE_M
        rate = seen[oid] / n
        assert rate == pytest.approx(1 - float(miss_probability(np.array(dist))), abs=0.08)
        sigma = 0.02 + 0.03 * dist
        assert np.std(errors[oid]) == pytest.approx(sigma, rel=0.25)


def test_the_oracle_never_reports_the_held_object() -> None:
    scene = load_scene("FloorPlan201", 0)
    pose = _facing_an_object("FloorPlan201")
    some = OracleDetector(noise=False).observe(scene, pose, seed=0)[0]
    holding = pose.model_copy(update={"held_object": some.object_id})
    assert some.object_id not in {
        d.object_id for d in OracleDetector(noise=False).observe(scene, holding, seed=0)
    }


# -- estimated actions to the goal -----------------------------------------------------------


def test_facing_the_way_to_go_costs_fewer_actions_than_facing_away() -> None:
    layout = load_layout("FloorPlan201")
    goal = np.array([2.0, 4.0])
    field = geodesic_field(layout, goal)
    start = np.array([[2.0, 2.5]])
    boxes = layout.blocking_array

    def cost(heading: float) -> float:
        return float(actions_to_goal(field, start, np.array([heading]), boxes)[0])

    facing, side, away = cost(0.0), cost(90.0), cost(180.0)  # +z is towards the goal
    assert np.isfinite(facing) and facing < side < away
    # One step of lookahead: facing away, the best first action is a step back (one action,
    # 0.25 m farther, so two actions' worth) rather than 12 rotations.
    assert away == pytest.approx(facing + 2.0, abs=0.3)
    # Inside the success disc it still pulls towards the object, down to PLAN_RADIUS_M.
    close = actions_to_goal(field, np.array([[2.0, 3.6]]), np.array([0.0]), boxes)[0]
    at = actions_to_goal(field, np.array([[2.0, 4.0 - PLAN_RADIUS_M]]), np.array([0.0]), boxes)
    assert close > 0 and at[0] == 0.0


def _candidate(score: float, first_collision: int | None) -> Any:
    from services.common.schemas.plan import CandidateOut, TrajectorySummary

    outcome = TrajectorySummary(
        collisions=0 if first_collision is None else 1,
        collision_severity=0.0 if first_collision is None else 0.5,
        goal_distance_start_m=2.0,
        goal_distance_end_m=1.5,
        final_pose=(0.0, 0.0, 0.0, 0.0),
        first_collision_step=first_collision,
    )
    return CandidateOut(
        actions=["MoveAhead"], logprob=-1.0, score=score, outcome=outcome, simulated=True
    )


def test_a_first_action_predicted_to_collide_ranks_below_a_free_one() -> None:
    from services.common.schemas.plan import Weights
    from services.planner.methods.evaluate import best_index

    bump_now, bump_later, free = _candidate(0.9, 0), _candidate(0.6, 3), _candidate(0.2, None)
    # The best score bumps at once: a candidate whose first action is free wins, and among
    # those the score decides (a later collision is only the score's business).
    assert best_index([bump_now, free, bump_later], Weights()) == 2
    # Without the collision term (the ablation), the score alone decides.
    assert best_index([bump_now, free, bump_later], Weights(collision=0.0)) == 0
    # When every first action collides, the score decides among them.
    assert best_index([_candidate(0.1, 0), bump_now], Weights()) == 1
