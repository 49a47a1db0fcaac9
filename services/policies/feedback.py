"""What the agent's history says about its failed moves (read by the proposers and the planner).

History entries are (pose the action was taken from, action). A MoveAhead that left the agent
where it was failed: something blocks the way from that pose, in that heading.
"""

from __future__ import annotations

from collections.abc import Sequence

from services.common.actions import Action
from services.common.schemas.base import AgentPose, HistoryStep

SAME_PLACE_M = 1e-6


def failed_moves(
    history: Sequence[HistoryStep], state: AgentPose
) -> list[tuple[float, float, float]]:
    """(x, z, rotation) of every MoveAhead in `history` that did not move the agent, oldest
    first; the pose after the last entry is `state`."""
    if not history:
        return []
    after = [(h.position.x, h.position.z) for h in history[1:]]
    after.append((state.position.x, state.position.z))
    return [
        (h.position.x, h.position.z, float(h.rotation))
        for h, nxt in zip(history, after, strict=True)
        if h.action is Action.MOVE_AHEAD
        and abs(h.position.x - nxt[0]) < SAME_PLACE_M
        and abs(h.position.z - nxt[1]) < SAME_PLACE_M
    ]
