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
    """Returns exactly `request.k` action sequences of exactly `request.h` valid actions."""

    name: str

    async def propose(self, request: ProposeRequest) -> ProposeResponse: ...


class Detector(Protocol):
    name: str

    async def detect(self, request: DetectRequest) -> DetectResponse: ...


class BackendUnavailable(RuntimeError):
    """A remote backend is down or too slow; the planner may fall back and flag the response."""
