"""Why the agent collided: each real collision of the chosen action, put in one of three causes.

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
- `unverified`: the replay below could not reproduce the planner's rollout (not expected).

The response reports a rollout's summary (collision count, severity, final pose), not its
steps, so first steps are read from a replay: the candidates are simulated again with the
library simulator, from the request's pose and the response's belief, under the plan's seed.
Each candidate draws noise from its own stream (rng_for(seed, index)) and the index a method
simulated a sequence under is not in the response (MCTS numbers them per wave), so a sequence
is tried under its first occurrence's index, then under every index, and the replay kept is
the first whose summary matches the response's exactly. Only steps with a real collision are
replayed, so the cost is small.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from clients.agent.loop import Step
from services.common.schemas.plan import (
    CandidateOut,
    PlanRequest,
    PlanResponse,
    ScoreTerms,
    Weights,
)
from services.common.schemas.rollout import CandidateSpec, Trajectory
from services.planner.belief import build_belief
from services.sim.simulate import RolloutSimulator

CAUSES = (
    "not_predicted",
    "every_candidate_collided",
    "score_preferred",
    "method_preferred",
    "unsimulated",
    "unverified",
)
_POSE_TOL = 1e-6


def _matches(traj: Trajectory, cand: CandidateOut) -> bool:
    o = cand.outcome
    if o is None:
        return False
    pose = traj.poses[-1]
    return (
        len(traj.collisions) == o.collisions
        and abs(sum(c.severity for c in traj.collisions) - o.collision_severity) < _POSE_TOL
        and all(abs(a - b) < _POSE_TOL for a, b in zip(pose, o.final_pose, strict=True))
    )


def replay(
    sim: RolloutSimulator, request: PlanRequest, response: PlanResponse
) -> list[Trajectory | None]:
    """Every candidate's rollout as the planner simulated it (None: not simulated, or no
    index reproduces the response's summary of it)."""
    cands = response.candidates
    belief = build_belief(request, list(response.belief))
    first: dict[tuple[str, ...], int] = {}
    for i, c in enumerate(cands):
        first.setdefault(tuple(a.value for a in c.actions), i)
    out: list[Trajectory | None] = [None] * len(cands)
    todo = [i for i, c in enumerate(cands) if c.outcome is not None]
    # first try: the index of the sequence's first occurrence (counterfactual's numbering)
    guesses = [first[tuple(a.value for a in cands[i].actions)] for i in todo]
    specs = [
        CandidateSpec(index=g, actions=list(cands[i].actions))
        for i, g in zip(todo, guesses, strict=True)
    ]
    for i, traj in zip(
        todo, sim.simulate(belief, specs, request.seed) if specs else [], strict=True
    ):
        if _matches(traj, cands[i]):
            out[i] = traj
    # the rest under every index (MCTS numbers its sequences per wave of rollouts)
    rest = [i for i in todo if out[i] is None]
    if rest:
        n = len(cands)
        specs = [
            CandidateSpec(index=j, actions=list(cands[i].actions)) for i in rest for j in range(n)
        ]
        trajs = sim.simulate(belief, specs, request.seed)
        for r, i in enumerate(rest):
            out[i] = next((t for t in trajs[r * n : (r + 1) * n] if _matches(t, cands[i])), None)
    return out


def _first_step_collided(traj: Trajectory) -> bool:
    return any(c.step == 0 for c in traj.collisions)


def _terms(c: CandidateOut) -> dict[str, Any]:
    t = c.terms or ScoreTerms(collision=0.0, goal_progress=0.0, likelihood=None, exploration=0.0)
    return {"actions": [a.value for a in c.actions], "score": c.score, **t.model_dump()}


def classify_collision(
    sim: RolloutSimulator, request: PlanRequest, response: PlanResponse
) -> tuple[str, dict[str, Any] | None]:
    """The cause of a real collision of this step's chosen action, and for `score_preferred`
    the chosen candidate's and the best free-first-step candidate's score terms."""
    chosen = response.candidates[response.chosen]
    if not chosen.simulated or chosen.outcome is None:
        return "unsimulated", None
    trajs = replay(sim, request, response)
    mine = trajs[response.chosen]
    if mine is None:
        return "unverified", None
    if not _first_step_collided(mine):
        return "not_predicted", None
    free = [
        c
        for c, t in zip(response.candidates, trajs, strict=True)
        if t is not None and not _first_step_collided(t)
    ]
    if not free:
        return "every_candidate_collided", None
    best = max(free, key=lambda c: c.score if c.score is not None else float("-inf"))
    detail = {
        "chosen": _terms(chosen),
        "alternative": _terms(best),
        "first_severity": next(c.severity for c in mine.collisions if c.step == 0),
    }
    higher = (best.score or 0.0) > (chosen.score or 0.0)
    return ("method_preferred" if higher else "score_preferred"), detail


class CollisionAudit:
    """The runner's per-step hook: causes of the episode's real collisions, and the simulated
    actions each planning call cost (rollouts x H, as the planner reports its rollouts)."""

    def __init__(self) -> None:
        self._sim: RolloutSimulator | None = None
        self.counts = dict.fromkeys(CAUSES, 0)
        self.preferred: list[dict[str, Any]] = []
        self.plans = 0
        self.sim_actions = 0

    def __call__(self, step: Step) -> None:
        self.plans += 1
        self.sim_actions += step.response.rollouts * step.request.h
        if not step.collided:
            return
        if self._sim is None:
            self._sim = RolloutSimulator()
        cause, detail = classify_collision(self._sim, step.request, step.response)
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
