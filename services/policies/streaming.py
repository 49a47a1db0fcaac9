"""Proposals as a stream of actions: what lets simulation start while a model still decodes.

A proposer that can stream implements `propose_stream`, yielding an action event as soon as
each action of each sequence is decoded and a done event with the whole answer last. Any
other proposer streams through `stream_proposals`, all at once when its answer is ready.
"""

from __future__ import annotations

from collections.abc import AsyncGenerator, Sequence

from services.common.actions import Action
from services.common.contracts import Proposer
from services.common.schemas.inference import (
    ProposeActionEvent,
    ProposeDoneEvent,
    ProposedSequence,
    ProposeRequest,
    ProposeResponse,
)

StreamEvent = ProposeActionEvent | ProposeDoneEvent


def action_events(sequences: Sequence[ProposedSequence], step: int) -> list[ProposeActionEvent]:
    """The events of every sequence's action at `step`; per-action log-probabilities are the
    sequence's mean when the backend gives no finer split."""
    return [
        ProposeActionEvent(index=i, step=step, action=s.actions[step], logprob=s.mean_logprob)
        for i, s in enumerate(sequences)
        if step < len(s.actions)
    ]


def streams(proposer: Proposer) -> bool:
    """Whether the proposer streams its actions itself (others come all at once)."""
    return getattr(proposer, "propose_stream", None) is not None


async def stream_proposals(
    proposer: Proposer, request: ProposeRequest
) -> AsyncGenerator[StreamEvent, None]:
    """The proposer's own stream, or its whole answer as one burst of events."""
    own = getattr(proposer, "propose_stream", None)
    if own is not None:
        async for event in own(request):
            yield event
        return
    response = await proposer.propose(request)
    for step in range(request.h):
        for event in action_events(response.sequences, step):
            yield event
    yield ProposeDoneEvent(response=response)


class StreamOrderError(ValueError):
    """An action event out of its sequence's order: the stream cannot be trusted."""


class Assembler:
    """Collects a stream's actions into sequences; knows which are complete."""

    def __init__(self, k: int, h: int) -> None:
        self.k, self.h = k, h
        self.actions: dict[int, list[Action]] = {}
        self.logprobs: dict[int, list[float]] = {}
        self.response: ProposeResponse | None = None

    def add(self, event: ProposeActionEvent) -> bool:
        """Record an action; True when it completes its sequence."""
        acts = self.actions.setdefault(event.index, [])
        if event.step != len(acts) or len(acts) >= self.h:
            raise StreamOrderError(f"action {event.step} of sequence {event.index} out of order")
        acts.append(event.action)
        self.logprobs.setdefault(event.index, []).append(event.logprob)
        return len(acts) == self.h

    def complete(self) -> list[int]:
        return sorted(i for i, a in self.actions.items() if len(a) == self.h)

    def sequences(self) -> list[tuple[int, ProposedSequence]]:
        """(stream index, sequence): the done event's, or (a broken stream) the complete ones
        assembled from their actions."""
        if self.response is not None:
            return list(enumerate(self.response.sequences))
        out = []
        for i in self.complete():
            total = sum(self.logprobs[i])
            seq = ProposedSequence(
                actions=self.actions[i], logprob=total, mean_logprob=total / self.h
            )
            out.append((i, seq))
        return out
