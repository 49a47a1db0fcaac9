"""HttpProposer / HttpDetector against the real inference app, and a full episode over HTTP."""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Iterator
from typing import Any

import httpx
import pytest

from services.common.background import BackgroundServer, free_port
from services.common.contracts import BackendUnavailable
from services.common.schemas.inference import DetectRequest, ProposeRequest, ProposeResponse
from services.common.settings import Settings
from services.inference.app import create_app as create_inference_app
from services.inference.inprocess import BASE_URL, running
from services.inference.registry import Backends
from services.planner.remote import HttpDetector, HttpProposer, RemoteRequestError
from services.policies.heuristic import HeuristicProposer
from services.policies.oracle import OracleDetector


def _propose(**kw: Any) -> ProposeRequest:
    body: dict[str, Any] = {
        "state": {"position": {"x": 0.0, "z": 0.0}},
        "goal": {"object_type": "Apple"},
        "k": 6,
        "h": 4,
    }
    body.update(kw)
    return ProposeRequest.model_validate(body)


@pytest.fixture
async def inference_http() -> AsyncIterator[httpx.AsyncClient]:
    async with running(create_inference_app(Settings.model_validate({}))) as client:
        yield client


async def test_http_proposer_and_detector_against_the_app(
    inference_http: httpx.AsyncClient,
) -> None:
    proposer = HttpProposer(BASE_URL, timeout_s=5.0, client=inference_http)
    resp = await proposer.propose(_propose())
    assert len(resp.sequences) == 6 and all(len(s.actions) == 4 for s in resp.sequences)
    detector = HttpDetector(BASE_URL, client=inference_http)
    dets = await detector.detect(
        DetectRequest.model_validate(
            {
                "image_b64": "",
                "scene": {"name": "FloorPlan1"},
                "pose": {"position": {"x": 0.0, "z": 0.0}},
            }
        )
    )
    assert dets.backend == "oracle"


async def test_4xx_is_a_request_error_not_an_outage(inference_http: httpx.AsyncClient) -> None:
    proposer = HttpProposer(BASE_URL, client=inference_http, backend="nope")
    with pytest.raises(RemoteRequestError) as err:
        await proposer.propose(_propose())
    assert err.value.status == 400


async def test_connection_refused_is_backend_unavailable() -> None:
    proposer = HttpProposer(f"http://127.0.0.1:{free_port()}", timeout_s=1.0)
    with pytest.raises(BackendUnavailable, match="unreachable"):
        await proposer.propose(_propose())
    await proposer.aclose()


class FailingProposer(HeuristicProposer):
    """A real backend that fails: as an outage (503) or as a bug of ours (500)."""

    def __init__(self, error: Exception) -> None:
        self.error = error

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        raise self.error


@pytest.mark.parametrize(
    ("error", "status"),
    [(BackendUnavailable("the GPU is busy"), 503), (RuntimeError("a bug in the backend"), 500)],
)
def test_a_5xx_from_the_service_is_backend_unavailable(error: Exception, status: int) -> None:
    backends = Backends(
        proposers={"heuristic": FailingProposer(error)}, detectors={"oracle": OracleDetector()}
    )
    with BackgroundServer(create_inference_app(Settings(), backends)) as srv:

        async def call() -> None:
            proposer = HttpProposer(srv.url, timeout_s=5.0)
            try:
                await proposer.propose(_propose())
            finally:
                await proposer.aclose()

        with pytest.raises(BackendUnavailable, match=str(status)):
            asyncio.run(call())


def test_a_slow_service_times_out_as_backend_unavailable() -> None:
    """A real server that answers after 2 s; the client gives up at its 0.3 s timeout."""
    from tests.planner.test_deadline import SlowHeuristic

    backends = Backends(
        proposers={"heuristic": SlowHeuristic(2.0)}, detectors={"oracle": OracleDetector()}
    )
    with BackgroundServer(create_inference_app(Settings(), backends)) as srv:

        async def call() -> float:
            proposer = HttpProposer(srv.url, timeout_s=0.3)
            t0 = time.perf_counter()
            try:
                with pytest.raises(BackendUnavailable, match="timed out"):
                    await proposer.propose(_propose())
            finally:
                await proposer.aclose()
            return time.perf_counter() - t0

        waited = asyncio.run(call())
    assert waited < 1.9  # it did not wait for the answer


@pytest.fixture
def servers() -> Iterator[tuple[str, str]]:
    """Inference service + planner service (proposer and detector = http), both on loopback."""
    from services.planner.app import create_app as create_planner_app

    with BackgroundServer(create_inference_app(Settings.model_validate({}))) as inf:
        planner_settings = Settings.model_validate(
            {
                "proposer": "http",
                "detector": "http",
                "inference_url": inf.url,
                "local_workers": 0,
                "inference_fallback": True,
            }
        )
        with BackgroundServer(create_planner_app(planner_settings)) as planner:
            yield inf.url, planner.url


def _episode(planner_url: str, steps: int, **agent: Any) -> Any:
    from clients.agent.client import PlannerClient
    from clients.agent.loop import run_episode

    client = PlannerClient(planner_url, timeout_s=30.0)
    # A generous deadline: a model on a shared CPU must not turn into a fallback here.
    return run_episode(
        client.plan,
        scene="FloorPlan1",
        placement_seed=0,
        target_type="Apple",
        k=6,
        h=4,
        seed=1,
        max_steps=steps,
        extra={"deadline_ms": 15_000.0},
        **agent,
    )


def test_full_episode_with_the_planner_using_the_inference_service(
    servers: tuple[str, str],
) -> None:
    inference_url, planner_url = servers
    run = _episode(planner_url, steps=6)
    assert run.steps >= 1
    assert all("proposer_fallback" not in s.degraded for s in run.log)
    # A remote proposer streams by default.
    assert _served(inference_url, "propose_stream") >= run.steps


def test_planner_falls_back_and_flags_degraded_when_inference_is_down() -> None:
    from services.planner.app import create_app as create_planner_app

    settings = Settings.model_validate(
        {
            "proposer": "http",
            "inference_url": f"http://127.0.0.1:{free_port()}",
            "inference_timeout_s": 0.5,
            "local_workers": 0,
            "inference_fallback": True,
        }
    )
    with BackgroundServer(create_planner_app(settings)) as planner:
        run = _episode(planner.url, steps=2)
    assert run.log and all("proposer_fallback" in s.degraded for s in run.log)


@pytest.mark.inference
def test_full_episode_with_the_tiny_llava_and_detr_over_http(tmp_path: Any) -> None:
    pytest.importorskip("torch", reason="needs the inference extra (torch)")
    pytest.importorskip("transformers", reason="needs the inference extra (transformers)")
    import os

    os.environ["HF_HUB_OFFLINE"] = "1"
    from tools.tiny_models import build_tiny_models

    paths = build_tiny_models(tmp_path)
    settings = {
        "proposer_backend": "transformers",
        "detector_backend": "detr",
        "llava_path": str(paths.llava),
        "detr_path": str(paths.detr),
        "device": "cpu",
    }
    with BackgroundServer(create_inference_app(Settings.model_validate(settings))) as inf:
        from services.planner.app import create_app as create_planner_app

        planner_settings = Settings.model_validate(
            {"proposer": "http", "detector": "http", "inference_url": inf.url, "local_workers": 0}
        )
        with BackgroundServer(create_planner_app(planner_settings)) as planner:
            # The agent sends its camera's RGB and depth: the planner's DETR sees them.
            run = _episode(planner.url, steps=3, frames=(64, 48))
        models = httpx.get(f"{inf.url}/v1/models").json()
        detects = _served(inf.url, "detect")
    assert run.steps == 3 and all(not s.degraded for s in run.log)
    assert run.last_response.candidates and models["default_proposer"] == "transformers"
    assert detects >= 3  # every step's frame went through DETR


def _served(url: str, route: str) -> float:
    """How many requests of `route` the inference service answered with 200."""
    for line in httpx.get(f"{url}/metrics").text.splitlines():
        if (
            line.startswith("foresight_inference_requests_total{")
            and f'route="{route}"' in line
            and 'status="200"' in line
        ):
            return float(line.rsplit(" ", 1)[1])
    return 0.0


def test_a_camera_frame_goes_through_the_detector_or_its_fallback() -> None:
    from services.planner.app import create_app as create_planner_app

    with BackgroundServer(create_inference_app(Settings.model_validate({}))) as inf:
        settings = Settings.model_validate(
            {"detector": "http", "inference_url": inf.url, "local_workers": 0}
        )
        with BackgroundServer(create_planner_app(settings)) as planner:
            run = _episode(planner.url, steps=3, frames=(96, 96))
        assert _served(inf.url, "detect") >= 3 and all(not s.degraded for s in run.log)
    # The same agent when the inference service is down: the oracle stands in, flagged.
    down = Settings.model_validate(
        {
            "detector": "http",
            "inference_url": f"http://127.0.0.1:{free_port()}",
            "inference_timeout_s": 0.5,
            "local_workers": 0,
        }
    )
    with BackgroundServer(create_planner_app(down)) as planner:
        run = _episode(planner.url, steps=2, frames=(96, 96))
    assert run.log and all("detector_fallback" in s.degraded for s in run.log)
    assert run.last_response is not None and run.last_response.belief  # the oracle saw things
