"""LLaVA proposer through vLLM's AsyncLLM (GPU image only; vllm is imported lazily).

One request per propose call with SamplingParams(n=K): vLLM fans it out into K child requests
that share the prompt's KV cache (child i is seeded seed + i). Structured outputs restrict every
sample to prompting.action_regex(H); `logprobs=0` makes vLLM fill `cumulative_logprob`, which under
the default `--logprobs-mode raw_logprobs` is the T=1 model log-likelihood renormalised over the
grammar-allowed tokens - the same quantity the transformers backend returns.

Written against vLLM 0.32 (StructuredOutputsParams; `guided_*` was removed in 0.12); see
docs/inference.md and shared/notes/research-serving.md.
"""

from __future__ import annotations

import asyncio
import json
import time
import uuid
from pathlib import Path
from typing import Any

from services.common.contracts import BackendUnavailable
from services.common.schemas.inference import ProposedSequence, ProposeRequest, ProposeResponse
from services.inference.images import decode_image
from services.policies.prompting import (
    action_regex,
    build_prompt,
    conversation,
    max_answer_chars,
    model_response,
    sampled_sequence,
)


def nested_quantization(path: str) -> str | None:
    """The quant method of a LLaVA whose quantization_config sits only in text_config.

    vLLM does not detect those (vllm#11122, AWQ VLMs), so it must be passed explicitly.
    """
    config_file = Path(path) / "config.json"
    if not config_file.is_file():
        return None
    config = json.loads(config_file.read_text())
    if "quantization_config" in config:
        return None
    nested = (config.get("text_config") or {}).get("quantization_config") or {}
    method = nested.get("quant_method")
    return str(method) if method else None


class VllmLlavaProposer:
    name = "vllm"
    local = True

    def __init__(
        self,
        path: str,
        *,
        dtype: str = "auto",
        max_model_len: int = 4096,
        gpu_memory_utilization: float = 0.85,
        enforce_eager: bool = False,
        engine_kwargs: dict[str, Any] | None = None,
    ) -> None:
        try:
            from vllm import AsyncEngineArgs
            from vllm.v1.engine.async_llm import AsyncLLM
        except ImportError as exc:
            raise BackendUnavailable(
                "the vllm backend needs the `vllm` extra (GPU image); install foresight[vllm]"
            ) from exc
        from transformers import AutoProcessor

        self.model_name = Path(path).name
        self.processor: Any = AutoProcessor.from_pretrained(path)  # type: ignore[no-untyped-call]
        extra = dict(engine_kwargs or {})
        method = nested_quantization(path)
        if method is not None and "quantization" not in extra:
            extra["quantization"] = method
            if method.startswith("awq") and dtype == "auto":
                dtype = "float16"  # AWQ kernels are fp16 only
        args = AsyncEngineArgs(
            model=path,
            dtype=dtype,
            max_model_len=max_model_len,
            gpu_memory_utilization=gpu_memory_utilization,
            limit_mm_per_prompt={"image": 1},
            enable_prefix_caching=True,
            enforce_eager=enforce_eager,
            seed=0,
            **extra,
        )
        self.engine: Any = AsyncLLM.from_engine_args(args)

    def sampling_params(self, request: ProposeRequest) -> Any:
        from vllm import SamplingParams
        from vllm.sampling_params import RequestOutputKind, StructuredOutputsParams

        greedy = request.temperature == 0.0
        return SamplingParams(
            n=1 if greedy else request.k,
            temperature=request.temperature,
            top_p=1.0 if greedy else request.top_p,
            seed=request.seed,
            max_tokens=max_answer_chars(request.h) + 1,  # + EOS
            logprobs=0,
            structured_outputs=StructuredOutputsParams(regex=action_regex(request.h)),
            output_kind=RequestOutputKind.FINAL_ONLY,
        )

    def engine_prompt(self, request: ProposeRequest) -> dict[str, Any]:
        text = self.processor.apply_chat_template(
            conversation(build_prompt(request)), add_generation_prompt=True, tokenize=False
        )
        prompt: dict[str, Any] = {"prompt": text}
        if request.image_b64 is not None:
            prompt["multi_modal_data"] = {"image": decode_image(request.image_b64)}
        return prompt

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        start = time.perf_counter()
        prompt = self.engine_prompt(request)
        params = self.sampling_params(request)
        request_id = f"propose-{uuid.uuid4().hex}"
        final: Any = None
        try:
            async for out in self.engine.generate(
                request_id=request_id, prompt=prompt, sampling_params=params
            ):
                final = out
        except asyncio.CancelledError:  # the client went away: free the engine's slots
            await self.engine.abort(request_id)
            raise
        if final is None:
            raise RuntimeError("vLLM returned no output")
        seqs: list[ProposedSequence] = []
        for completion in final.outputs:
            if completion.finish_reason not in ("stop", "length") or completion.text is None:
                raise RuntimeError(f"vLLM sample ended with {completion.finish_reason!r}")
            seqs.append(
                sampled_sequence(completion.text, float(completion.cumulative_logprob), request.h)
            )
        while len(seqs) < request.k:  # greedy: one sample, repeated
            seqs.append(seqs[len(seqs) % max(1, len(final.outputs))])
        return model_response(
            request, seqs, backend=self.name, model=self.model_name, started=start
        )

    async def aclose(self) -> None:
        self.engine.shutdown()
