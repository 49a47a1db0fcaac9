"""Propose and simulate at once: rollouts are fed each action as soon as it is decoded.

The answer is the one the unstreamed path gives for the same request (the same sequences,
each distinct one simulated under the index of its first occurrence, the same scores); only
the time differs. A stream that breaks half way keeps the candidates that were complete
(flagged `proposer_stream_broken`); one that broke before any was complete, or ran past the
proposer's share of the deadline with none, raises BackendUnavailable like any failed
proposer (the planner then falls back).
"""

from __future__ import annotations

import asyncio
import logging
import time

from services.common.actions import Action
from services.common.clock import now_ms
from services.common.contracts import BackendUnavailable
from services.common.schemas.inference import ProposeActionEvent, ProposedSequence
from services.planner.methods.base import StepContext
from services.planner.methods.evaluate import Evaluated, propose_request, proposer_due, score
from services.policies.streaming import Assembler, StreamOrderError, stream_proposals

log = logging.getLogger(__name__)


async def propose_streamed(
    ctx: StepContext, k: int, temperature: float, top_p: float
) -> tuple[list[ProposedSequence], float, Evaluated]:
    """(sequences, propose_ms, their evaluation); simulate_ms is the time simulation took
    beyond the end of proposing (the rest overlapped it)."""
    r = ctx.request
    t0 = time.perf_counter()
    stream = ctx.executor.open_stream(ctx.simulation_belief(), r.h, r.seed, ctx.deadline_unix_ms)
    asm = Assembler(k, r.h)
    broken: BaseException | None = None
    try:
        async with asyncio.timeout(max(0.0, (proposer_due(ctx) - now_ms()) / 1000.0)):
            async for event in stream_proposals(
                ctx.proposer, propose_request(ctx, k, temperature, top_p)
            ):
                if isinstance(event, ProposeActionEvent):
                    asm.add(event)
                    stream.push(event.index, event.action)
                else:
                    asm.response = event.response
    except (BackendUnavailable, TimeoutError, StreamOrderError) as exc:
        broken = exc
    complete = set(asm.complete())
    for index in asm.actions:
        if index not in complete:
            stream.abandon(index)
    if asm.response is not None and not _agrees(asm):
        log.error("the proposer's stream and its answer disagree; using the streamed actions")
        asm.response = None
    if broken is not None or asm.response is None:
        asm.response = None
        if not complete:
            await stream.results()  # lets the executor clean up what it queued
            raise BackendUnavailable(f"the proposer's stream broke: {broken}") from broken
    propose_ms = (time.perf_counter() - t0) * 1000
    pairs = asm.sequences()
    first: dict[tuple[Action, ...], int] = {}
    rollout_of = [first.setdefault(tuple(s.actions), i) for i, s in pairs]
    t1 = time.perf_counter()
    result = await stream.results()
    seqs = [s for _, s in pairs]
    evaluated = score(ctx, seqs, rollout_of, result, time.perf_counter() - t1)
    if broken is not None or len(seqs) < k:
        evaluated.degraded.append("proposer_stream_broken")
    return seqs, propose_ms, evaluated


def _agrees(asm: Assembler) -> bool:
    assert asm.response is not None
    seqs = asm.response.sequences
    return len(seqs) == asm.k and all(
        list(s.actions) == asm.actions.get(i, []) for i, s in enumerate(seqs)
    )
