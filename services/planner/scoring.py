"""Scoring a simulated candidate (paper, section 2):

    S = -w1 * collision + w2 * goal_progress + w3 * action_likelihood + w4 * exploration

Each term is normalised to a comparable scale:
- collision: the sum of collision severities (1.0 / 0.5 / 0.2) divided by the number of
  actions H, in [0, 1];
- goal_progress: the reduction in estimated actions to the believed goal over the rollout
  (services/sim/cost_to_go.py: geodesic distance plus the turns needed to face the way to
  go), divided by H, so in [-1, 1] (up to 2 with the pickup bonus below); when that estimate
  is absent, geodesic metres gained over
  the most H moves can gain (H x 0.25 m); +1 more when a pickup goal ends with the goal object
  in hand; 0 while the goal has not been located;
- action_likelihood: the geometric-mean probability of the actions, exp(mean log-prob), in (0, 1];
  absent when the proposer gave no log-probabilities (a model server without logprobs), and
  then left out of S rather than guessed: the other terms alone rank the candidates;
- exploration: the fraction of the rollout's 0.5 m cells that the recent history has not
  visited, in [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from services.common.actions import MOVE_STEP_M
from services.common.schemas.plan import ScoreTerms, TrajectorySummary, Weights
from services.common.schemas.rollout import EXPLORATION_CELL_M, Trajectory


def score_terms(
    trajectory: Trajectory,
    mean_logprob: float | None,
    visited: set[tuple[int, int]],
    *,
    pickup_goal: bool = False,
) -> ScoreTerms:
    h = max(len(trajectory.action_success), 1)
    collision = sum(c.severity for c in trajectory.collisions) / h
    progress = 0.0
    d = trajectory.goal_distance_m
    cost = trajectory.actions_to_goal
    if cost is not None and math.isfinite(cost[0]) and math.isfinite(cost[1]):
        progress = (cost[0] - cost[1]) / h
    elif d is not None and len(d) >= 2 and math.isfinite(d[0]) and math.isfinite(d[-1]):
        progress = (d[0] - d[-1]) / (h * MOVE_STEP_M)
    if pickup_goal and trajectory.holding_goal:
        progress += 1.0
    likelihood = None if mean_logprob is None else math.exp(max(mean_logprob, -50.0))
    cells = trajectory.cells_visited
    exploration = sum(1 for c in cells if c not in visited) / len(cells) if cells else 0.0
    return ScoreTerms(
        collision=collision,
        goal_progress=progress,
        likelihood=likelihood,
        exploration=exploration,
    )


def total_score(terms: ScoreTerms, w: Weights) -> float:
    likelihood = 0.0 if terms.likelihood is None else w.likelihood * terms.likelihood
    return (
        -w.collision * terms.collision
        + w.goal * terms.goal_progress
        + likelihood
        + w.exploration * terms.exploration
    )


def summarise(trajectory: Trajectory) -> TrajectorySummary:
    d = trajectory.goal_distance_m
    first = min(trajectory.collisions, key=lambda c: c.step, default=None)
    return TrajectorySummary(
        collisions=len(trajectory.collisions),
        collision_severity=sum(c.severity for c in trajectory.collisions),
        goal_distance_start_m=d[0] if d else -1.0,
        goal_distance_end_m=d[-1] if d else -1.0,
        final_pose=trajectory.poses[-1],
        first_collision_step=first.step if first is not None else None,
        first_collision_severity=first.severity if first is not None else None,
    )


def visited_cells(
    points: Iterable[tuple[float, float]], cell_m: float = EXPLORATION_CELL_M
) -> set[tuple[int, int]]:
    return {(math.floor(x / cell_m), math.floor(z / cell_m)) for x, z in points}
