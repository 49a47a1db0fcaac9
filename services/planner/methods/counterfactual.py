"""The paper's method: K proposals, each simulated forward and scored; act on the best."""

from __future__ import annotations

from services.common.schemas.inference import DEFAULT_TEMPERATURE
from services.planner.methods.base import Decision, StepContext
from services.planner.methods.evaluate import best_index, propose, sampling, simulate_and_score
from services.planner.methods.streamed import propose_streamed


class Counterfactual:
    name = "counterfactual"

    async def choose(self, ctx: StepContext) -> Decision:
        t, p = sampling(ctx, DEFAULT_TEMPERATURE)
        if ctx.stream:
            seqs, propose_ms, ev = await propose_streamed(ctx, ctx.request.k, t, p)
        else:
            seqs, propose_ms = await propose(ctx, ctx.request.k, t, p)
            ev = await simulate_and_score(ctx, seqs)
        degraded = list(ev.degraded)
        if ev.rollouts == 0:
            degraded.append("no_rollouts")
        return Decision(
            chosen=best_index(
                ev.candidates, ctx.request.weights, ctx.request.avoid_first_collision
            ),
            candidates=ev.candidates,
            rollouts=ev.rollouts,
            degraded=degraded,
            propose_ms=propose_ms,
            simulate_ms=ev.simulate_ms,
            score_ms=ev.score_ms,
        )
