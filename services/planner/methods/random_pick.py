"""Random selection baseline: K proposals, one picked uniformly at random, no scoring."""

from __future__ import annotations

import numpy as np

from services.planner.methods.base import Decision, StepContext
from services.planner.methods.evaluate import propose, unsimulated


class RandomPick:
    name = "random"

    async def choose(self, ctx: StepContext) -> Decision:
        r = ctx.request
        t = 0.7 if r.temperature is None else r.temperature
        p = 0.9 if r.top_p is None else r.top_p
        seqs, ms = await propose(ctx, r.k, t, p)
        rng = np.random.default_rng(np.random.SeedSequence([r.seed, 31]))
        return Decision(
            chosen=int(rng.integers(len(seqs))), candidates=unsimulated(seqs), propose_ms=ms
        )
