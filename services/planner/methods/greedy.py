"""Greedy chain-of-thought baseline: one sample at T = 0.2, no simulation."""

from __future__ import annotations

from services.common.schemas.inference import GREEDY_TEMPERATURE
from services.planner.methods.base import Decision, StepContext
from services.planner.methods.evaluate import propose, sampling, unsimulated


class Greedy:
    name = "greedy"

    async def choose(self, ctx: StepContext) -> Decision:
        t, p = sampling(ctx, GREEDY_TEMPERATURE)
        seqs, ms = await propose(ctx, 1, t, p)
        return Decision(chosen=0, candidates=unsimulated(seqs), propose_ms=ms)
