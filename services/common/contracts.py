"""What the planner asks of a proposer and a detector; each backend implements one of these."""

from __future__ import annotations

from typing import Protocol

from services.common.schemas.inference import (
    DetectRequest,
    DetectResponse,
    ProposeRequest,
    ProposeResponse,
)


class Proposer(Protocol):
    """Returns `request.k` action sequences of exactly `request.h` valid actions, less the
    samples that failed the action grammar (counted in the response's `dropped`, never guessed).

    `local` is True for a proposer that computes in this process: the planner waits for it
    whatever the deadline, while a remote one is abandoned when it would make the plan late.
    """

    name: str
    local: bool

    async def propose(self, request: ProposeRequest) -> ProposeResponse: ...


class Detector(Protocol):
    name: str
    local: bool

    async def detect(self, request: DetectRequest) -> DetectResponse: ...


class BackendUnavailable(RuntimeError):
    """A remote backend is down or too slow; the planner may fall back and flag the response."""


class NoValidSamples(BackendUnavailable):
    """Every sample the model drew failed the action grammar: as good as no answer."""

    def __init__(self, message: str, dropped: int) -> None:
        super().__init__(message)
        self.dropped = dropped
