"""Random selection baseline: K proposals, one picked uniformly at random, no scoring."""

from __future__ import annotations

import numpy as np

from services.common.schemas.inference import DEFAULT_TEMPERATURE
from services.planner.methods.base import Decision, StepContext
from services.planner.methods.evaluate import propose, sampling, unsimulated


class RandomPick:
    name = "random"

    async def choose(self, ctx: StepContext) -> Decision:
        r = ctx.request
        t, p = sampling(ctx, DEFAULT_TEMPERATURE)
        seqs, ms = await propose(ctx, r.k, t, p)
        rng = np.random.default_rng(np.random.SeedSequence([r.seed, 31]))
        return Decision(
            chosen=int(rng.integers(len(seqs))), candidates=unsimulated(seqs), propose_ms=ms
        )
