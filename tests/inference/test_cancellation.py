"""A client that gives up on /v1/propose stops the backend's work (vLLM: engine.abort)."""

from __future__ import annotations

import asyncio
import contextlib
import time

import httpx

from services.common.background import BackgroundServer
from services.common.schemas.inference import ProposeRequest, ProposeResponse
from services.common.settings import Settings
from services.inference.app import create_app
from services.inference.registry import Backends
from services.policies.heuristic import HeuristicProposer
from services.policies.oracle import OracleDetector

BODY = {"state": {"position": {"x": 0.0, "z": 0.0}}, "goal": {"object_type": "Apple"}, "k": 4}


class SlowProposer(HeuristicProposer):
    """The heuristic backend behind a 3 s wait, recording whether it was cancelled."""

    def __init__(self) -> None:
        self.cancelled = False
        self.finished = False

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        try:
            await asyncio.sleep(3.0)
        except asyncio.CancelledError:
            self.cancelled = True
            raise
        self.finished = True
        return self.propose_sync(request)


def test_a_disconnected_client_cancels_the_backend_work() -> None:
    slow = SlowProposer()
    backends = Backends(proposers={"heuristic": slow}, detectors={"oracle": OracleDetector()})
    with BackgroundServer(create_app(Settings.model_validate({}), backends)) as srv:
        with contextlib.suppress(httpx.ReadTimeout):  # the client gives up and hangs up
            httpx.post(srv.url + "/v1/propose", json=BODY, timeout=0.3)
        deadline = time.monotonic() + 2.0
        while not slow.cancelled and time.monotonic() < deadline:
            time.sleep(0.05)
    assert slow.cancelled and not slow.finished
