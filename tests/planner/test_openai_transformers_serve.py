"""The OpenAI-compatible proposer against a real server: `transformers serve` on the tiny LLaVA.

`transformers serve` is an OpenAI-compatible server with none of the extras: it ignores `n` and
`logprobs`, takes no grammar parameter, and the tiny model's random weights answer garbage. So
it checks the honest paths: a server that answers fewer samples than asked, text outside the
grammar dropped and counted (never repaired), a grammar parameter the server refuses named in a
502, and the planner falling back with all of it in the response.
"""

from __future__ import annotations

import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from services.common.background import free_port
from services.common.contracts import NoValidSamples
from services.common.schemas.inference import ProposeRequest
from services.planner.openai_compat import OpenAIProposer
from services.planner.remote import RemoteRequestError
from tests.planner.factories import plan_body
from tests.planner.model_servers import serving
from tests.planner.openai_helpers import openai_settings, plan_with
from tests.propose_requests import propose_request

pytestmark = [pytest.mark.inference, pytest.mark.slow]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str]]:
    """(base URL, model name) of `transformers serve` on the tiny LLaVA."""
    pytest.importorskip("torch", reason="needs the inference extra (torch)")
    pytest.importorskip("openai", reason="needs transformers[serving] (the dev extra)")
    from tools.tiny_models import build_tiny_models

    root = tmp_path_factory.mktemp("transformers-serve")
    llava = str(build_tiny_models(root).llava)
    cli = shutil.which("transformers", path=str(Path(sys.executable).parent))
    assert cli is not None, "transformers' command line is not installed beside this python"
    port = free_port()
    cmd = [cli, "serve", llava, "--host", "127.0.0.1", "--port", str(port)]
    cmd += ["--device", "cpu", "--dtype", "float32", "--log-level", "warning"]
    url = f"http://127.0.0.1:{port}/v1"
    env = {"HF_HUB_OFFLINE": "1"}
    with serving(cmd, url + "/models", log=root / "serve.log", wait_s=240, env=env):
        yield url, llava


def _request() -> ProposeRequest:
    return propose_request(image=False, k=3, h=4, seed=5)


@pytest.mark.parametrize("per_request", [1, 64])
async def test_garbage_and_missing_samples_are_dropped_and_counted(
    server: tuple[str, str], per_request: int
) -> None:
    url, model = server
    proposer = OpenAIProposer(
        url, model, structured="none", samples_per_request=per_request, timeout_s=120
    )
    try:
        # The text first, straight from the server: it is not 4 actions of the grammar.
        body = proposer._body(_request(), proposer.messages(_request()), 1, 5)
        raw = (await proposer.client.complete(body)).choices[0].message.content or ""
        assert raw and not raw.startswith(("MoveAhead", "Rotate", "Look", "Pickup", "Put"))
        with pytest.raises(NoValidSamples) as err:
            await proposer.propose(_request())
        # per_request=1: three answers, all garbage; 64: one answer (n ignored) + two missing.
        assert err.value.dropped == 3
    finally:
        await proposer.aclose()


async def test_a_grammar_parameter_the_server_refuses_is_named(server: tuple[str, str]) -> None:
    url, model = server
    proposer = OpenAIProposer(url, model, structured="vllm", timeout_s=120)
    try:
        with pytest.raises(RemoteRequestError) as err:
            await proposer.propose(_request())
    finally:
        await proposer.aclose()
    assert err.value.status == 422 and "structured_outputs" in err.value.detail
    assert "OpenAI-compatible proposer" in err.value.backend


async def test_the_planner_falls_back_and_reports_the_dropped_samples(
    server: tuple[str, str],
) -> None:
    url, model = server
    settings = openai_settings(
        url,
        model,
        openai_structured="none",
        openai_samples_per_request=1,
        openai_timeout_s=120,
    )
    # The longest deadline: on two busy cores the server may take seconds.
    r = await plan_with(settings, plan_body(K=3, deadline_ms=20_000.0))
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["proposals_dropped"] == 3
    assert {"proposals_dropped", "proposer_fallback"} <= set(out["degraded"])
    assert len(out["candidates"]) == 3  # the heuristic's
