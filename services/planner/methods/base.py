"""What every planning method gets and returns."""

from __future__ import annotations

from collections.abc import Awaitable
from dataclasses import dataclass, field
from typing import Protocol

from services.common.contracts import Proposer
from services.common.schemas.plan import CandidateOut, PlanRequest
from services.common.schemas.rollout import Belief
from services.planner.executors.base import RolloutExecutor


@dataclass
class StepContext:
    request: PlanRequest
    belief: Belief  # what the proposer is told
    proposer: Proposer
    executor: RolloutExecutor
    deadline_unix_ms: float
    visited: set[tuple[int, int]]
    # The belief with this step's detections, when perception runs beside proposing (a
    # remote detector); None: `belief` already has them.
    perceived: Awaitable[Belief] | None = None
    stream: bool = False  # feed rollouts action by action as the proposer decodes
    # What the proposer's answers said (methods/evaluate.py `propose`), for the response.
    proposer_degraded: list[str] = field(default_factory=list)
    proposals_dropped: int = 0

    async def simulation_belief(self) -> Belief:
        return self.belief if self.perceived is None else await self.perceived


@dataclass
class Decision:
    chosen: int
    candidates: list[CandidateOut]
    rollouts: int = 0
    degraded: list[str] = field(default_factory=list)
    propose_ms: float = 0.0
    simulate_ms: float = 0.0
    score_ms: float = 0.0


class PlanningMethod(Protocol):
    name: str

    async def choose(self, ctx: StepContext) -> Decision: ...
