"""Estimated actions to the goal from a pose on the action lattice.

Geodesic metres alone cannot tell a pose facing the way to go from one facing a wall: both
are the same distance away. One step of lookahead on the lattice can:

    cost(p, h) = 0                                          inside the goal region
               = min over headings h' of  rotations(h -> h') + 1 + d(p + 0.25 m * dir(h')) / 0.25

where d is the geodesic distance field and a heading whose next position is not free is
excluded. The unit is actions (a 15-degree rotation or a 0.25 m move), so reducing it by one
is one action's worth of progress.

Inside the goal region the estimate keeps pulling towards the believed object until
PLAN_RADIUS_M: the belief is noisy (centimetres to decimetres), so stopping at the very edge of
the 0.5 m success disc would often stop just outside the true one. Outside the region every
estimate carries the same constant (the inner leg), so the two pieces join without a step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from services.common.actions import HEADINGS, MOVE_STEP_M, ROTATE_STEP_DEG
from services.sim.paths import DistanceField
from services.sim.physics import angle_diff_deg, first_blocker
from services.sim.scene import AGENT_RADIUS_M

PLAN_RADIUS_M = 0.3
_HEADINGS_DEG: NDArray[np.float64] = np.arange(HEADINGS, dtype=np.float64) * ROTATE_STEP_DEG
_DIRS = np.stack([np.sin(np.deg2rad(_HEADINGS_DEG)), np.cos(np.deg2rad(_HEADINGS_DEG))], axis=1)


def actions_to_goal(
    field: DistanceField,
    xz: NDArray[np.float64],
    heading_deg: NDArray[np.float64],
    boxes: NDArray[np.float64],
) -> NDArray[np.float64]:
    """(P,) estimated actions to the goal region for P poses; inf where unreachable.

    `boxes` are the blocking footprints: a heading counts only if its move is free by the
    simulator's own exact test (the distance grid alone is coarser than that test).
    """
    xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
    heading = np.asarray(heading_deg, dtype=np.float64).reshape(-1)
    here = field.at(xz)
    ahead = xz[:, None, :] + MOVE_STEP_M * _DIRS[None, :, :]  # (P, 24, 2)
    nxt = field.at(ahead)
    blocked = first_blocker(ahead.reshape(-1, 2), boxes, AGENT_RADIUS_M).reshape(nxt.shape) >= 0
    nxt = np.where(blocked, np.inf, nxt)
    turn = np.abs(angle_diff_deg(_HEADINGS_DEG[None, :], heading[:, None]))
    via = np.round(turn / ROTATE_STEP_DEG) + 1.0 + nxt / MOVE_STEP_M
    best = np.min(via, axis=1)
    # Where no move leads anywhere free (quantised corners), fall back to distance alone.
    best = np.where(np.isfinite(best), best, here / MOVE_STEP_M)
    inner_leg = max(field.success_radius - PLAN_RADIUS_M, 0.0) / MOVE_STEP_M
    to_object = np.hypot(xz[:, 0] - field.goal_xz[0], xz[:, 1] - field.goal_xz[1])
    inside = np.maximum(to_object - PLAN_RADIUS_M, 0.0) / MOVE_STEP_M
    return np.asarray(np.where(here <= 0.0, np.minimum(inside, inner_leg), best + inner_leg))
