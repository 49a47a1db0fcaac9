"""Heuristics alone (Table 2): uniformly random candidates, fully simulated and scored."""

from __future__ import annotations

import math
import time

import numpy as np

from services.common.actions import ACTIONS
from services.common.schemas.inference import ProposedSequence
from services.planner.methods.base import Decision, StepContext
from services.planner.methods.evaluate import best_index, simulate_and_score


def uniform_sequences(k: int, h: int, seed: int) -> list[ProposedSequence]:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 37]))
    idx = rng.integers(len(ACTIONS), size=(k, h))
    lp = -math.log(len(ACTIONS))
    return [
        ProposedSequence(
            actions=[ACTIONS[int(i)] for i in row],
            logprob=lp * h,
            mean_logprob=lp,
            text=", ".join(ACTIONS[int(i)].value for i in row),
        )
        for row in idx
    ]


class HeuristicOnly:
    name = "heuristic_only"

    async def choose(self, ctx: StepContext) -> Decision:
        t0 = time.perf_counter()
        seqs = uniform_sequences(ctx.request.k, ctx.request.h, ctx.request.seed)
        ms = (time.perf_counter() - t0) * 1000
        ev = await simulate_and_score(ctx, seqs)
        return Decision(
            chosen=best_index(
                ev.candidates, ctx.request.weights, ctx.request.avoid_first_collision
            ),
            candidates=ev.candidates,
            rollouts=ev.rollouts,
            degraded=ev.degraded,
            propose_ms=ms,
            simulate_ms=ev.simulate_ms,
            score_ms=ev.score_ms,
        )
