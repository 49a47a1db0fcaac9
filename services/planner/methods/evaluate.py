"""Shared steps of the methods: ask the proposer, simulate distinct candidates, score them."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from services.common.actions import Action
from services.common.contracts import NoValidSamples
from services.common.images import BadInput
from services.common.schemas.inference import DEFAULT_TOP_P, ProposedSequence, ProposeRequest
from services.common.schemas.plan import CandidateOut, Degraded, Weights
from services.common.schemas.rollout import CandidateSpec
from services.planner.deadline import SIMULATE_RESERVE_SHARE, before
from services.planner.errors import PlanError
from services.planner.executors.base import ExecutorResult
from services.planner.methods.base import StepContext
from services.planner.scoring import score_terms, summarise, total_score


@dataclass
class Evaluated:
    candidates: list[CandidateOut]
    rollouts: int
    degraded: list[str]
    simulate_ms: float
    score_ms: float


def propose_request(ctx: StepContext, k: int, temperature: float, top_p: float) -> ProposeRequest:
    r = ctx.request
    return ProposeRequest(
        image_b64=r.observation.image_b64,
        depth_b64=r.observation.depth_b64,
        fov_deg=r.observation.fov_deg,
        state=r.state,
        goal=r.goal,
        objects=ctx.belief.objects,
        goal_object_id=ctx.belief.goal_object_id,
        history=r.history[-64:],
        k=k,
        h=r.h,
        temperature=temperature,
        top_p=top_p,
        seed=r.seed,
    )


def proposer_due(ctx: StepContext) -> float:
    """When the proposer must have answered: a share of the budget is left for simulation
    and scoring (services/planner/deadline.py)."""
    return ctx.deadline_unix_ms - SIMULATE_RESERVE_SHARE * ctx.request.deadline_ms


async def propose(
    ctx: StepContext, k: int, temperature: float, top_p: float
) -> tuple[list[ProposedSequence], float]:
    t0 = time.perf_counter()
    call = ctx.proposer.propose(propose_request(ctx, k, temperature, top_p))
    try:
        resp = await (call if ctx.proposer.local else before(call, proposer_due(ctx), "proposer"))
    except NoValidSamples as exc:  # the planner falls back; the count still goes out
        _note_dropped(ctx, exc.dropped)
        raise
    except BadInput as exc:  # an in-process proposer that reads the frames could not
        raise PlanError(f"observation.{exc.field or 'image_b64'}", str(exc)) from None
    _note_dropped(ctx, resp.dropped)
    if not resp.likelihood_available:
        _note(ctx, Degraded.LIKELIHOOD_UNAVAILABLE)
    return list(resp.sequences), (time.perf_counter() - t0) * 1000


def _note_dropped(ctx: StepContext, dropped: int) -> None:
    if dropped:
        ctx.proposals_dropped += dropped
        _note(ctx, Degraded.PROPOSALS_DROPPED)


def _note(ctx: StepContext, flag: Degraded) -> None:
    if flag not in ctx.proposer_degraded:
        ctx.proposer_degraded.append(flag)


def sampling(ctx: StepContext, default_temperature: float) -> tuple[float, float]:
    """The request's temperature and top-p, or the method's defaults."""
    r = ctx.request
    t = default_temperature if r.temperature is None else r.temperature
    return t, (DEFAULT_TOP_P if r.top_p is None else r.top_p)


def unsimulated(seqs: Sequence[ProposedSequence]) -> list[CandidateOut]:
    return [CandidateOut(actions=s.actions, logprob=s.logprob) for s in seqs]


def first_occurrences(seqs: Sequence[ProposedSequence]) -> dict[tuple[Action, ...], int]:
    """Each distinct sequence and the position of its first occurrence: the candidate index
    its rollout is simulated under (its random stream), whether all K arrive at once or
    stream in one by one."""
    first: dict[tuple[Action, ...], int] = {}
    for i, s in enumerate(seqs):
        first.setdefault(tuple(s.actions), i)
    return first


async def simulate_and_score(ctx: StepContext, seqs: Sequence[ProposedSequence]) -> Evaluated:
    """Identical sequences are simulated once and share their outcome."""
    t0 = time.perf_counter()
    first = first_occurrences(seqs)
    specs = [CandidateSpec(index=i, actions=list(a)) for a, i in first.items()]
    belief = await ctx.simulation_belief()
    result = await ctx.executor.run(belief, specs, ctx.request.seed, ctx.deadline_unix_ms)
    t1 = time.perf_counter()
    return score(ctx, seqs, [first[tuple(s.actions)] for s in seqs], result, t1 - t0)


def score(
    ctx: StepContext,
    seqs: Sequence[ProposedSequence],
    rollout_of: Sequence[int],
    result: ExecutorResult,
    simulate_s: float,
) -> Evaluated:
    """Score every sequence on the rollout it maps to (`rollout_of[i]`, a candidate index)."""
    t1 = time.perf_counter()
    pickup = ctx.request.goal.type == "pickup"
    out = []
    for s, index in zip(seqs, rollout_of, strict=True):
        traj = result.trajectories.get(index)
        if traj is None:
            out.append(CandidateOut(actions=s.actions, logprob=s.logprob))
            continue
        terms = score_terms(traj, s.mean_logprob, ctx.visited, pickup_goal=pickup)
        out.append(
            CandidateOut(
                actions=s.actions,
                logprob=s.logprob,
                terms=terms,
                score=total_score(terms, ctx.request.weights),
                outcome=summarise(traj),
                simulated=True,
            )
        )
    t2 = time.perf_counter()
    return Evaluated(
        candidates=out,
        rollouts=len(result.trajectories),
        degraded=list(result.degraded),
        simulate_ms=simulate_s * 1000,
        score_ms=(t2 - t1) * 1000,
    )


def best_index(
    candidates: Sequence[CandidateOut], weights: Weights | None = None, avoid_first: bool = True
) -> int:
    """Highest score; ties broken by log-likelihood, then by order. Unsimulated ones rank last.

    With a collision weight (w1 > 0), a candidate whose FIRST action is predicted to collide
    ranks below every candidate whose first action is predicted free. Only the first action is
    executed; a collision later in a rollout is a consequence of actions that the next step
    replans, but the first one's collision is what the agent is about to do. Folded into the
    score's average, a certain collision now weighed the same as a hypothetical one at step H,
    and goal progress or a cheaper later record outweighed it (docs/results/README.md).
    """
    safe_first = avoid_first and (weights is None or weights.collision > 0)

    def key(i: int) -> tuple[int, int, float, float, int]:
        c = candidates[i]
        logprob = -math.inf if c.logprob is None else c.logprob
        first_free = not (
            safe_first and c.outcome is not None and c.outcome.first_collision_step == 0
        )
        return (1 if c.score is not None else 0, int(first_free), c.score or 0.0, logprob, -i)

    return max(range(len(candidates)), key=key)
