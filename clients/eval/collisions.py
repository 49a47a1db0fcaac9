"""Why the agent collided: each real collision of the chosen action, put in one of five causes.

A collision is a MoveAhead of the chosen candidate that failed in the agent's world. For each
one the hook (`CollisionAudit`, called on every `Step`) asks what the planner knew:

- `not_predicted`: the chosen candidate's simulated FIRST step was free; the world disagreed
  (the belief simulator differs from the world, or the world's actuation noise moved the
  agent differently than the rollout's noise did).
- `every_candidate_collided`: the first step was predicted to collide, and so was every other
  simulated candidate's first step: the planner had no candidate that avoided this collision.
- `score_preferred`: the first step was predicted to collide, yet a simulated candidate whose
  first step was free existed and scored lower. The chosen candidate's and the best such
  alternative's score terms are recorded (the alternative may still collide later in its
  rollout: its collision term says so).
- `method_preferred`: as `score_preferred`, but the free candidate scored HIGHER: the method's
  own rule, not the score, chose (MCTS acts on the most visited root action).
- `unsimulated`: the chosen candidate was never simulated (greedy, random): nothing predicted.

Everything is read from the response: each simulated candidate's summary says at which step
its rollout first collided and how hard (`first_collision_step`, `first_collision_severity`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from clients.agent.loop import Step
from services.common.schemas.plan import (
    CandidateOut,
    PlanResponse,
    ScoreTerms,
    Weights,
)

CAUSES = (
    "not_predicted",
    "every_candidate_collided",
    "score_preferred",
    "method_preferred",
    "unsimulated",
)


def _first_step_collided(c: CandidateOut) -> bool:
    return c.outcome is not None and c.outcome.first_collision_step == 0


def _terms(c: CandidateOut) -> dict[str, Any]:
    t = c.terms or ScoreTerms(collision=0.0, goal_progress=0.0, likelihood=None, exploration=0.0)
    return {"actions": [a.value for a in c.actions], "score": c.score, **t.model_dump()}


def classify_collision(response: PlanResponse) -> tuple[str, dict[str, Any] | None]:
    """The cause of a real collision of this step's chosen action, and for `score_preferred`
    (or `method_preferred`) the chosen candidate's and the best free-first-step candidate's
    score terms."""
    chosen = response.candidates[response.chosen]
    if not chosen.simulated or chosen.outcome is None:
        return "unsimulated", None
    if not _first_step_collided(chosen):
        return "not_predicted", None
    free = [c for c in response.candidates if c.outcome is not None and not _first_step_collided(c)]
    if not free:
        return "every_candidate_collided", None
    best = max(free, key=lambda c: c.score if c.score is not None else float("-inf"))
    detail = {
        "chosen": _terms(chosen),
        "alternative": _terms(best),
        "first_severity": chosen.outcome.first_collision_severity,
    }
    higher = (best.score or 0.0) > (chosen.score or 0.0)
    return ("method_preferred" if higher else "score_preferred"), detail


class CollisionAudit:
    """The runner's per-step hook: causes of the episode's real collisions, and the simulated
    actions each planning call cost (rollouts x H, as the planner reports its rollouts)."""

    def __init__(self) -> None:
        self.counts = dict.fromkeys(CAUSES, 0)
        self.preferred: list[dict[str, Any]] = []
        self.plans = 0
        self.sim_actions = 0

    def __call__(self, step: Step) -> None:
        self.plans += 1
        self.sim_actions += step.response.rollouts * step.request.h
        if not step.collided:
            return
        cause, detail = classify_collision(step.response)
        self.counts[cause] += 1
        if detail is not None:
            self.preferred.append({"step": step.index, "cause": cause, **detail})

    @property
    def sim_steps_per_plan(self) -> float:
        return round(self.sim_actions / self.plans, 3) if self.plans else 0.0

    def summary(self) -> dict[str, Any]:
        return {"counts": dict(self.counts), "details": list(self.preferred)}


def cause_counts(rows: Sequence[dict[str, Any]]) -> dict[str, int] | None:
    """Summed cause counts over results rows; None when no row recorded them (old files)."""
    recorded = [r["collision_causes"] for r in rows if r.get("collision_causes")]
    if not recorded:
        return None
    return {c: sum(int(r["counts"].get(c, 0)) for r in recorded) for c in CAUSES}


TERMS = ("collision", "goal_progress", "likelihood", "exploration")
SEVERITIES = (1.0, 0.5, 0.2)


def weighted_deltas(
    rows: Sequence[dict[str, Any]], w: Weights
) -> tuple[int, dict[str, float], int]:
    """Over a method's `score_preferred` collisions: how many, the mean of each weighted term
    of the chosen candidate minus the alternative's (collision as the penalty -w1 * term, so
    every entry is what that term added to the chosen one's lead), and in how many the
    alternative's rollout collided later too."""
    details = [
        d
        for r in rows
        if r.get("collision_causes")
        for d in r["collision_causes"].get("details", [])
        if d.get("cause") == "score_preferred"
    ]
    scale = {"collision": -w.collision, "goal_progress": w.goal,
             "likelihood": w.likelihood, "exploration": w.exploration}  # fmt: skip
    sums = dict.fromkeys(TERMS, 0.0)
    for d in details:
        for t in TERMS:
            a, b = d["chosen"][t], d["alternative"][t]
            sums[t] += scale[t] * ((a or 0.0) - (b or 0.0))
    later = sum(1 for d in details if d["alternative"]["collision"] > 0)
    n = len(details)
    out = {t: (v / n if n else float("nan")) for t, v in sums.items()}
    for sev in SEVERITIES:  # the first step's collision: wall 1.0, furniture 0.5, small 0.2
        out[f"severity {sev:g}"] = float(
            sum(1 for d in details if abs(d.get("first_severity", -1.0) - sev) < 1e-9)
        )
    return n, out, later
