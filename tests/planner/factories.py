"""Small builders for planner tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from services.common.schemas.plan import PlanRequest
from services.common.schemas.rollout import CollisionEvent, Trajectory
from services.sim.physics import bearing_deg, first_blocker, segment_hits_boxes
from services.sim.scene import AGENT_RADIUS_M
from services.sim.scenes import load_scene


def trajectory(
    *,
    collisions: list[float] = (),  # type: ignore[assignment]
    distances: list[float] | None = None,
    cells: list[tuple[int, int]] | None = None,
    h: int = 5,
    holding_goal: bool = False,
) -> Trajectory:
    return Trajectory(
        index=0,
        poses=[(0.0, 0.0, 0.0, 0.0)] * (h + 1),
        action_success=[True] * h,
        collisions=[
            CollisionEvent(step=i, object_id=f"Box|{i}", object_type="Wall", severity=s)
            for i, s in enumerate(collisions)
        ],
        goal_distance_m=distances,
        cells_visited=cells or [(0, 0)],
        holding_goal=holding_goal,
    )


def plan_body(**overrides: Any) -> dict[str, Any]:
    body: dict[str, Any] = {
        "scene": {"name": "FloorPlan201", "placement_seed": 0},
        "goal": {"object_type": "TeddyBear"},
        "state": {"position": {"x": 4.0, "y": 0.9, "z": 4.0}, "rotation": 0.0},
        "K": 6,
        "H": 4,
        "seed": 3,
    }
    body.update(overrides)
    return body


def plan_request(**overrides: Any) -> PlanRequest:
    return PlanRequest.model_validate(plan_body(**overrides))


def easy_start(scene_name: str, seed: int = 0) -> tuple[str, dict[str, float]]:
    """A target type and a free start 1.2-2 m from it, facing it, with a clear straight line."""
    from services.sim.controller import Controller

    scene = load_scene(scene_name, seed)
    c = Controller(scene=scene, renderImage=False)
    reach = c.reachable_positions(seed_xz=(c.world.x, c.world.z))
    boxes = scene.layout.blocking_array
    for obj in scene.objects:
        goal = np.array([[obj.x, obj.z]])
        d = np.hypot(reach[:, 0] - obj.x, reach[:, 1] - obj.z)
        for i in np.argsort(np.abs(d - 1.6)):
            if not 1.2 <= d[i] <= 2.0:
                continue
            start = reach[i : i + 1]
            # The corridor must be clear for the agent's width, not just a line.
            end = start + (goal - start) * ((d[i] - 0.45) / d[i])
            clear = bool(first_blocker(end, boxes, AGENT_RADIUS_M)[0] < 0)
            for off in (-0.22, 0.0, 0.22):
                n = np.array([[-(goal - start)[0, 1], (goal - start)[0, 0]]]) / d[i]
                if segment_hits_boxes(start + off * n, end + off * n, boxes).any():
                    clear = False
            if clear:
                heading = float(np.round(bearing_deg(start[0], goal[0]) / 15.0) * 15.0 % 360)
                return obj.object_type, {
                    "x": float(start[0, 0]),
                    "z": float(start[0, 1]),
                    "rotation": heading,
                    "horizon": 0.0,
                }
    raise AssertionError(f"no easy start in {scene_name}")
