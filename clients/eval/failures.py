"""Failure categories of a failed episode, by documented rules over the runner's diagnostics.

Rules, applied in this order (the first that matches wins):

1. collision deadlock: >= 5 failed MoveAheads among the last 10 steps
   (`failed_moves_last10 >= 5`).
2. loop: some (0.25 m cell, heading) pose was occupied >= 4 times (`max_pose_visits >= 4`).
3. perception error: the target type was never in the belief, or a believed target lay more than
   1 m from every real instance (`not target_believed or false_belief`).
4. simulation mismatch: at least one step where the chosen candidate's rollout predicted its
   first action (the one executed) free but the executed MoveAhead collided
   (`sim_mismatches >= 1`): with belief "perceived", a collision with furniture the planner
   had not seen is one (the runner counts those too, `unseen_fixture_collisions`).
5. insufficient horizon: the agent never came within H moves (H * 0.25 m) of geodesic distance
   to the goal region (`min_geodesic_m > horizon_m`).
6. heuristic limit: otherwise.

The paper names deadlock and loop for greedy CoT; the rules apply to every method the same way,
so the categories are comparable between rows.
"""

from __future__ import annotations

from typing import Any

CATEGORIES = (
    "collision_deadlock",
    "loop",
    "perception_error",
    "simulation_mismatch",
    "insufficient_horizon",
    "heuristic_limit",
)
DEADLOCK_FAILED_MOVES = 5
LOOP_VISITS = 4


def classify(diag: dict[str, Any]) -> str:
    if diag.get("failed_moves_last10", 0) >= DEADLOCK_FAILED_MOVES:
        return "collision_deadlock"
    if diag.get("max_pose_visits", 0) >= LOOP_VISITS:
        return "loop"
    if not diag.get("target_believed", True) or diag.get("false_belief", False):
        return "perception_error"
    if diag.get("sim_mismatches", 0) >= 1:
        return "simulation_mismatch"
    if diag.get("min_geodesic_m", 0.0) > diag.get("horizon_m", float("inf")):
        return "insufficient_horizon"
    return "heuristic_limit"


def breakdown(results: list[Any]) -> dict[str, int]:
    """Counts of each category over the failed episodes."""
    out = {c: 0 for c in CATEGORIES}
    for r in results:
        f = r["failure"] if isinstance(r, dict) else r.failure
        if f:
            out[f] = out.get(f, 0) + 1
    return out
