"""Keeping remote calls inside a plan's deadline.

A plan's answer is due at its absolute deadline. Perception may use the first quarter of the
budget; the proposer must answer early enough to leave a quarter for simulation and scoring.
A remote backend that would overrun is abandoned as unavailable, so the planner falls back to
its local stand-ins (flagged in the response) instead of answering late.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import TypeVar

from services.common.clock import now_ms
from services.common.contracts import BackendUnavailable

T = TypeVar("T")

PERCEIVE_SHARE = 0.25
SIMULATE_RESERVE_SHARE = 0.25


async def before(awaitable: Awaitable[T], due_unix_ms: float, what: str) -> T:
    """Await `awaitable`, or raise BackendUnavailable if it is not done by `due_unix_ms`."""
    remaining_s = (due_unix_ms - now_ms()) / 1000.0
    if remaining_s <= 0:
        if asyncio.iscoroutine(awaitable):
            awaitable.close()
        raise BackendUnavailable(f"no time left in the plan's deadline for the {what}")
    try:
        return await asyncio.wait_for(awaitable, timeout=remaining_s)
    except TimeoutError:
        raise BackendUnavailable(
            f"the {what} did not answer within the plan's deadline ({remaining_s * 1000:.0f} ms)"
        ) from None
