"""OpenAIProposer: K candidate sequences from an OpenAI-compatible chat-completions server.

One request carries `n` samples (`openai_samples_per_request`, for servers that ignore `n`:
1, and then request i is seeded seed + i, as vLLM seeds the children of an n-request). The
prompt is prompting.build_prompt's, versioned; the grammar is imposed as the server allows
(grammar.py) and checked strictly on every answer. Log-likelihoods come from the server's
`logprobs`; a server that gives none gets an answer with `likelihood_available: false` and null
log-probs, and the planner leaves the likelihood term out of its score rather than guess it.
`local = False`: the planner abandons this proposer when it would make a plan late.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Coroutine
from typing import Any

import httpx

from services.common.contracts import NoValidSamples
from services.common.schemas.inference import ProposedSequence, ProposeRequest, ProposeResponse
from services.common.settings import Settings
from services.planner.openai_compat.client import ChatCompletionsClient
from services.planner.openai_compat.grammar import (
    Structured,
    answer_logprob,
    grammar_params,
    max_tokens,
    parse,
)
from services.planner.openai_compat.wire import (
    ChatCompletion,
    Choice,
    chat_messages,
    image_data_url,
)
from services.policies.prompting import GrammarError, build_prompt

log = logging.getLogger("foresight.planner.openai")

_SEED_MOD = 2**63  # seeds stay in the int64 range servers accept


class OpenAIProposer:
    name = "openai"
    local = False

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        api_key: str | None = None,
        structured: Structured = "vllm",
        logprobs: bool = True,
        samples_per_request: int = 64,
        timeout_s: float = 10.0,
        client: httpx.AsyncClient | None = None,
    ) -> None:
        self.client = ChatCompletionsClient(
            base_url, model, api_key=api_key, timeout_s=timeout_s, client=client
        )
        self.model = model
        self.structured: Structured = structured
        self.logprobs = logprobs
        self.samples_per_request = samples_per_request

    @classmethod
    def from_settings(cls, settings: Settings) -> OpenAIProposer:
        assert settings.openai_base_url and settings.openai_model  # Settings checks both
        return cls(
            settings.openai_base_url,
            settings.openai_model,
            api_key=settings.openai_api_key,
            structured=settings.openai_structured,
            logprobs=settings.openai_logprobs,
            samples_per_request=settings.openai_samples_per_request,
            timeout_s=settings.openai_timeout_s,
        )

    def __repr__(self) -> str:
        return f"OpenAIProposer({self.client.label}, structured={self.structured!r})"

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        start = time.perf_counter()
        greedy = request.temperature == 0.0
        draws = 1 if greedy else request.k  # greedy: one answer, repeated K times
        batches = _batches(draws, self.samples_per_request)
        messages = self.messages(request)  # once: the image is most of every request
        answers = await _all(
            [
                self.client.complete(
                    self._body(request, messages, n, (request.seed + offset) % _SEED_MOD)
                )
                for offset, n in batches
            ]
        )
        choices: list[Choice] = []
        for answer, (_, n) in zip(answers, batches, strict=True):
            # A server that ignores `n` answers fewer; more than asked are not ours to use.
            choices += sorted(answer.choices, key=lambda c: c.index)[:n]
        samples = [s for s in (self._sample(c, request.h) for c in choices) if s is not None]
        dropped = draws - len(samples)
        if not samples:
            raise NoValidSamples(
                f"{self.client.label}: none of {draws} samples was {request.h} actions of the "
                "action grammar",
                dropped=dropped,
            )
        if dropped:
            log.warning("%s: dropped %d of %d samples", self.client.label, dropped, draws)
        with_likelihood = all(s.logprob is not None for s in samples)
        if not with_likelihood:  # all or none, so that the candidates are scored alike
            blank = {"logprob": None, "mean_logprob": None}
            samples = [s.model_copy(update=blank) for s in samples]
        if greedy:
            samples = samples * request.k
        return ProposeResponse(
            sequences=samples,
            dropped=dropped,
            likelihood_available=with_likelihood,
            backend=self.name,
            model=self.model,
            prompt_version=build_prompt(request).version,
            elapsed_ms=(time.perf_counter() - start) * 1000.0,
        )

    async def aclose(self) -> None:
        await self.client.aclose()

    @staticmethod
    def messages(request: ProposeRequest) -> list[dict[str, object]]:
        """The conversation sent for `request`: its frame, then the versioned prompt."""
        image = None if request.image_b64 is None else image_data_url(request.image_b64)
        return chat_messages(build_prompt(request), image)

    def _body(
        self, request: ProposeRequest, messages: list[dict[str, object]], n: int, seed: int
    ) -> dict[str, object]:
        greedy = request.temperature == 0.0
        body: dict[str, object] = {
            "messages": messages,
            "n": n,
            "temperature": request.temperature,
            "top_p": 1.0 if greedy else request.top_p,
            "seed": seed,
            "max_tokens": max_tokens(self.structured, request.h),
            "stream": False,
        }
        if self.logprobs:
            body["logprobs"] = True
        body.update(grammar_params(self.structured, request.h))
        return body

    def _sample(self, choice: Choice, h: int) -> ProposedSequence | None:
        """The choice as a sequence, or None (dropped) if it is not h actions of the grammar."""
        text = choice.message.content
        if text is None or choice.finish_reason not in (None, "stop", "length"):
            return None
        try:
            actions = parse(self.structured, text, h)
        except GrammarError:
            return None
        tokens = choice.logprobs.content if choice.logprobs is not None else None
        logprob = None
        if tokens is not None and self.logprobs:
            logprob = answer_logprob(self.structured, text, [(t.token, t.logprob) for t in tokens])
            if not math.isfinite(logprob):
                return None  # a broken sample (vLLM reports NaN for an aborted one)
        return ProposedSequence(
            actions=actions,
            logprob=logprob,
            mean_logprob=None if logprob is None else logprob / h,
            text=text,
        )


async def _all(calls: list[Coroutine[Any, Any, ChatCompletion]]) -> list[ChatCompletion]:
    """Every answer, or the first failure, which cancels the requests still running."""
    tasks = [asyncio.ensure_future(c) for c in calls]
    try:
        return list(await asyncio.gather(*tasks))
    finally:
        for task in tasks:
            task.cancel()


def _batches(total: int, per_request: int) -> list[tuple[int, int]]:
    """(first sample's offset, samples) per request."""
    return [(i, min(per_request, total - i)) for i in range(0, total, per_request)]
