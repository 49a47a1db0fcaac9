"""Which believed object is the goal: one rule for the planner's scorer and the proposers."""

from __future__ import annotations

import math
from collections.abc import Sequence

from services.common.schemas.base import AgentPose, BelievedObject

DISTANCE_PENALTY_PER_M = 0.05


def choose_goal(
    objects: Sequence[BelievedObject], object_type: str, pose: AgentPose
) -> BelievedObject | None:
    """The goal-type object with the best confidence, less 0.05 per metre of distance."""
    p = pose.position
    candidates = [o for o in objects if o.object_type == object_type]
    if not candidates:
        return None
    return max(
        candidates,
        key=lambda o: (
            o.confidence
            - DISTANCE_PENALTY_PER_M * math.hypot(o.position.x - p.x, o.position.z - p.z)
        ),
    )
