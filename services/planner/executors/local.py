"""The `local` executor: rollouts in a process pool on this machine (or inline, workers=0)."""

from __future__ import annotations

import asyncio
import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

from services.common.schemas.rollout import Belief, CandidateSpec, Trajectory
from services.planner.executors.base import ExecutorResult
from services.sim.simulate import RolloutSimulator

_worker_sim: RolloutSimulator | None = None  # one per pool process, built by _init_worker


def _init_worker() -> None:
    global _worker_sim
    _worker_sim = RolloutSimulator()


def _run_chunk(
    belief: Belief, chunk: list[CandidateSpec], seed: int, deadline_unix_ms: float
) -> list[Trajectory]:
    assert _worker_sim is not None, "pool process not initialised"
    # A chunk that waited in the pool's queue past its plan's deadline is not worth running:
    # skipping it keeps one late plan from delaying the next (a running chunk cannot be
    # cancelled, but one batch of K rollouts takes about a millisecond).
    if time.time() * 1000 > deadline_unix_ms:
        return []
    return _worker_sim.simulate(belief, chunk, seed)


def chunked(items: Sequence[CandidateSpec], parts: int) -> list[list[CandidateSpec]]:
    parts = max(1, min(parts, len(items)))
    return [list(items[i::parts]) for i in range(parts)]


class LocalExecutor:
    """Splits the K candidates into one chunk per pool process.

    Results do not depend on how candidates are split: every candidate draws from its own
    stream, rng_for(seed, candidate.index).
    """

    name = "local"

    def __init__(self, workers: int = 2) -> None:
        self.workers = workers
        self._inline = RolloutSimulator()
        self._pool: ProcessPoolExecutor | None = None
        if workers > 0:
            # "spawn", not fork: a forked child would inherit the server's signal handlers and
            # threads (uvicorn's), ignore SIGTERM and could outlive the service.
            self._pool = ProcessPoolExecutor(
                max_workers=workers,
                initializer=_init_worker,
                mp_context=multiprocessing.get_context("spawn"),
            )

    async def warm_up(self) -> None:
        """Start every pool process now rather than on the first plan."""
        if self._pool is None:
            return
        loop = asyncio.get_running_loop()
        futs = [loop.run_in_executor(self._pool, os.getpid) for _ in range(self.workers * 2)]
        await asyncio.gather(*futs)

    async def run(
        self,
        belief: Belief,
        candidates: Sequence[CandidateSpec],
        seed: int,
        deadline_unix_ms: float,
    ) -> ExecutorResult:
        if not candidates:
            return ExecutorResult({})
        if self._pool is None:
            trajs = self._inline.simulate(belief, candidates, seed)
            return ExecutorResult({t.index: t for t in trajs})
        loop = asyncio.get_running_loop()
        chunks = chunked(candidates, self.workers)
        futs: list[asyncio.Future[list[Trajectory]]] = []
        owner: dict[asyncio.Future[list[Trajectory]], list[CandidateSpec]] = {}
        for chunk in chunks:
            cf: Future[list[Trajectory]] = self._pool.submit(
                _run_chunk, belief, chunk, seed, deadline_unix_ms
            )
            fut = asyncio.wrap_future(cf, loop=loop)
            futs.append(fut)
            owner[fut] = chunk
        timeout = max(0.0, deadline_unix_ms / 1000.0 - time.time())
        done, pending = await asyncio.wait(futs, timeout=timeout)
        result = ExecutorResult({})
        for fut in done:
            for t in fut.result():
                result.trajectories[t.index] = t
        for fut in pending:
            fut.cancel()
            result.missing.extend(c.index for c in owner[fut])
        if result.missing:
            result.degraded.append("rollout_deadline")
        return result

    async def status(self) -> dict[str, Any]:
        return {"ready": True, "executor": self.name, "workers": max(self.workers, 1)}

    async def aclose(self) -> None:
        if self._pool is not None:
            # Join the pool processes: uvicorn re-raises SIGTERM right after shutdown, and
            # processes left to exit on their own would outlive the service.
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
