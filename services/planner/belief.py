"""Perception into belief: detections (given, detected or oracle) merged with the memory."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from services.common.schemas.base import AgentPose, BelievedObject, Detection
from services.common.schemas.plan import PlanRequest
from services.common.schemas.rollout import Belief
from services.policies.goal import choose_goal
from services.sim.physics import angle_diff_deg
from services.sim.scene import CAMERA_HEIGHT_M

MERGE_RADIUS_M = 0.5
NEGATIVE_EVIDENCE = 0.3
FORGET_BELOW = 0.15
VIEW_MARGIN_DEG = 5.0  # only objects well inside the view count as 'should have been seen'
MAX_BELIEVED = 256


def detections_to_objects(detections: Sequence[Detection]) -> list[BelievedObject]:
    out = []
    for d in detections:
        if d.position is None:
            continue  # a 2-D box without depth cannot be placed in the world
        oid = d.object_id or (f"{d.object_type}|det|{d.position.x:+06.2f}|{d.position.z:+06.2f}")
        out.append(
            BelievedObject(
                object_id=oid, object_type=d.object_type, position=d.position, confidence=d.score
            )
        )
    return out


def in_view(
    pose: AgentPose,
    obj: BelievedObject,
    fov_deg: float = 90.0,
    reach_m: float = 1.5,
) -> bool:
    """Whether a remembered object lies well inside the camera's view (occlusion ignored)."""
    dx = obj.position.x - pose.position.x
    dz = obj.position.z - pose.position.z
    dist = math.hypot(dx, dz)
    if dist > reach_m:
        return False
    bearing = math.degrees(math.atan2(dx, dz))
    off = float(angle_diff_deg(np.asarray(bearing), np.asarray(float(pose.rotation))))
    below = math.degrees(math.atan2(CAMERA_HEIGHT_M - obj.position.y, max(dist, 1e-6)))
    half = fov_deg / 2 - VIEW_MARGIN_DEG
    return abs(off) <= half and abs(below - pose.horizon) <= half


def merge(
    memory: Sequence[BelievedObject],
    seen: Sequence[BelievedObject],
    pose: AgentPose | None = None,
    fov_deg: float = 90.0,
) -> list[BelievedObject]:
    """New sightings replace remembered objects of the same type within 0.5 m (or same id).

    Negative evidence: a remembered object that should be in view but was not seen loses 30%
    of its confidence, and is forgotten below 0.15 — so a false positive does not lure the
    agent for the rest of the episode, while a real object survives a few detector misses.
    """
    kept: list[BelievedObject] = []
    for m in memory:
        if (
            pose is not None
            and in_view(pose, m, fov_deg)
            and not any(s.object_type == m.object_type for s in seen)
        ):
            conf = m.confidence * (1.0 - NEGATIVE_EVIDENCE)
            if conf < FORGET_BELOW:
                continue
            m = m.model_copy(update={"confidence": conf})
        replaced = any(
            s.object_id == m.object_id
            or (
                s.object_type == m.object_type
                and (s.position.x - m.position.x) ** 2 + (s.position.z - m.position.z) ** 2
                < MERGE_RADIUS_M**2
            )
            for s in seen
        )
        if not replaced:
            kept.append(m)
    merged = [*seen, *kept]
    return merged[:MAX_BELIEVED]


def build_belief(request: PlanRequest, objects: list[BelievedObject]) -> Belief:
    best = choose_goal(objects, request.goal.object_type, request.state)
    goal_id = best.object_id if best is not None else None
    return Belief(
        scene=request.scene,
        agent=request.state,
        objects=objects,
        goal=request.goal,
        goal_object_id=goal_id,
    )
