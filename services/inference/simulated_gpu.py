"""A model of one GPU under a cost profile: the inference service's waits when it runs under
`FORESIGHT_PROFILE` (services/common/cost_profile.py).

- LLM calls: one prefill at a time (a new prompt holds the GPU for `prefill_ms`), then one
  decode step after another; every step of every call in flight costs
  `decode_step_ms x (1 + slowdown_per_sequence x (sequences decoding now - 1))`, so requests
  that share the GPU slow each other the way continuous batching does: each step gets a bit
  slower per sequence added, not K times slower. (A real engine interleaves prefill chunks
  with decode steps; here prefills queue, which overstates waits only under many agents.)
- Detection: one image at a time, `detect_ms` each.

The proposals and detections themselves come from the wrapped backend; the waits are added.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Awaitable, Callable

from services.common.contracts import Detector, Proposer
from services.common.cost_profile import CostProfile
from services.common.schemas.inference import (
    DetectRequest,
    DetectResponse,
    ProposeDoneEvent,
    ProposeRequest,
    ProposeResponse,
)
from services.policies.streaming import StreamEvent, action_events


class SimulatedGpu:
    def __init__(self, profile: CostProfile) -> None:
        self.profile = profile
        self.decoding = 0  # sequences in decode now, over every call in flight
        self._prefill = asyncio.Lock()
        self._detector = asyncio.Lock()

    async def generate(
        self, k: int, h: int, on_action: Callable[[int], Awaitable[None]] | None = None
    ) -> None:
        """Wait as long as k sequences of h actions take; `on_action(t)` when action t of
        every sequence is decoded (sequences decode in lockstep, as with n=k sampling)."""
        llm = self.profile.llm
        async with self._prefill:
            await asyncio.sleep(llm.prefill_ms / 1000.0)
        self.decoding += k
        try:
            for step in range(1, llm.steps(h) + 1):
                slow = 1.0 + llm.slowdown_per_sequence * (self.decoding - 1)
                await asyncio.sleep(llm.decode_step_ms * slow / 1000.0)
                done, rest = divmod(step, llm.tokens_per_action)
                if on_action is not None and rest == 0 and done <= h:
                    await on_action(done - 1)
        finally:
            self.decoding -= k

    async def detect(self) -> None:
        async with self._detector:
            await asyncio.sleep(self.profile.detect_ms / 1000.0)


class _Profiled:
    """What both wrappers share: the wrapped backend's name, the profile in the model's name,
    and closing the wrapped backend."""

    local = False

    def __init__(self, inner: Proposer | Detector, gpu: SimulatedGpu) -> None:
        self.gpu = gpu
        self.name = inner.name
        self.model_name = f"{getattr(inner, 'model_name', inner.name)} @ {gpu.profile.name}"
        self._closable = inner

    async def aclose(self) -> None:
        close = getattr(self._closable, "aclose", None)
        if close is not None:
            await close()


class ProfiledProposer(_Profiled):
    """A backend's proposals, delivered when the profiled GPU would have decoded them."""

    def __init__(self, inner: Proposer, gpu: SimulatedGpu) -> None:
        super().__init__(inner, gpu)
        self.inner = inner

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        t0 = time.perf_counter()
        response = await self.inner.propose(request)
        await self.gpu.generate(request.k, request.h)
        return self._timed(response, t0)

    async def propose_stream(self, request: ProposeRequest) -> AsyncIterator[StreamEvent]:
        t0 = time.perf_counter()
        response = await self.inner.propose(request)
        steps: asyncio.Queue[int | None] = asyncio.Queue()

        async def decoded(step: int) -> None:
            steps.put_nowait(step)

        async def run() -> None:
            try:
                await self.gpu.generate(request.k, request.h, decoded)
            finally:
                steps.put_nowait(None)

        task = asyncio.create_task(run())
        try:
            while (step := await steps.get()) is not None:
                for event in action_events(response.sequences, step):
                    yield event
            await task
        finally:
            task.cancel()
        yield ProposeDoneEvent(response=self._timed(response, t0))

    def _timed(self, response: ProposeResponse, t0: float) -> ProposeResponse:
        return response.model_copy(
            update={"elapsed_ms": (time.perf_counter() - t0) * 1000.0, "model": self.model_name}
        )


class ProfiledDetector(_Profiled):
    """A backend's detections, delivered after the profiled detector's time per image."""

    def __init__(self, inner: Detector, gpu: SimulatedGpu) -> None:
        super().__init__(inner, gpu)
        self.inner = inner

    async def detect(self, request: DetectRequest) -> DetectResponse:
        t0 = time.perf_counter()
        response = await self.inner.detect(request)
        await self.gpu.detect()
        return response.model_copy(
            update={"elapsed_ms": (time.perf_counter() - t0) * 1000.0, "model": self.model_name}
        )
