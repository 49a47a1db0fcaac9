"""The planner's clients of the inference service: HttpProposer and HttpDetector.

Connection errors, timeouts and 5xx answers raise BackendUnavailable, which the planner turns
into its fallback (heuristic proposer / oracle detector) and a `degraded` flag. A 4xx answer is
our own request being wrong, so it raises RemoteRequestError instead of silently falling back.
"""

from __future__ import annotations

from collections.abc import AsyncGenerator
from typing import TypeVar

import httpx
from pydantic import BaseModel, TypeAdapter, ValidationError

from services.common.contracts import BackendUnavailable
from services.common.schemas.inference import (
    DetectRequest,
    DetectResponse,
    ProposeErrorEvent,
    ProposeEvent,
    ProposeRequest,
    ProposeResponse,
)
from services.policies.streaming import StreamEvent

R = TypeVar("R", bound=BaseModel)
_EVENTS: TypeAdapter[ProposeEvent] = TypeAdapter(ProposeEvent)


class RemoteRequestError(ValueError):
    """A backend refused the request (4xx): a bug or a misconfiguration on the planner's side.

    `backend` names it in the planner's 502 answer ("the inference service", "the OpenAI-
    compatible proposer at ...").
    """

    def __init__(self, status: int, detail: str, backend: str = "the inference service") -> None:
        super().__init__(f"{backend} answered {status}: {detail}")
        self.status = status
        self.detail = detail
        self.backend = backend


class InferenceClient:
    """One pooled AsyncClient; `client` may be injected (tests: httpx.ASGITransport)."""

    def __init__(
        self,
        base_url: str,
        timeout_s: float = 5.0,
        client: httpx.AsyncClient | None = None,
        backend: str | None = None,
        token: str | None = None,
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self.timeout = httpx.Timeout(timeout_s, connect=min(timeout_s, 2.0))
        self._owns_client = client is None
        self.client = client if client is not None else httpx.AsyncClient(timeout=self.timeout)
        self.params = {"backend": backend} if backend else {}
        self.headers = {"content-type": "application/json"}
        if token:
            self.headers["authorization"] = f"Bearer {token}"

    async def post(self, path: str, body: BaseModel, response_type: type[R]) -> R:
        url = f"{self.base_url}{path}"
        try:
            resp = await self.client.post(
                url,
                content=body.model_dump_json(),
                headers=self.headers,
                params=self.params,
                timeout=self.timeout,
            )
        except httpx.TimeoutException as exc:
            raise BackendUnavailable(f"{url} timed out after {self.timeout.read}s") from exc
        except httpx.TransportError as exc:
            raise BackendUnavailable(f"{url} unreachable: {type(exc).__name__}: {exc}") from exc
        if resp.status_code >= 500:
            raise BackendUnavailable(f"{url} answered {resp.status_code}: {resp.text[:200]}")
        if resp.status_code >= 400:
            raise RemoteRequestError(resp.status_code, resp.text[:500])
        try:
            return response_type.model_validate_json(resp.content)
        except ValidationError as exc:
            raise BackendUnavailable(f"{url} sent an invalid {response_type.__name__}") from exc

    async def stream(self, path: str, body: BaseModel) -> AsyncGenerator[bytes, None]:
        """POST and yield the answer's lines (NDJSON); errors as `post` raises them. A stream
        that breaks half way raises BackendUnavailable after the lines that arrived."""
        url = f"{self.base_url}{path}"
        try:
            async with self.client.stream(
                "POST",
                url,
                content=body.model_dump_json(),
                headers=self.headers,
                params=self.params,
                timeout=self.timeout,
            ) as resp:
                if resp.status_code >= 400:
                    text = (await resp.aread()).decode(errors="replace")
                    if resp.status_code >= 500:
                        raise BackendUnavailable(f"{url} answered {resp.status_code}: {text[:200]}")
                    raise RemoteRequestError(resp.status_code, text[:500])
                async for line in resp.aiter_lines():
                    if line:
                        yield line.encode()
        except httpx.TimeoutException as exc:
            raise BackendUnavailable(f"{url} timed out after {self.timeout.read}s") from exc
        except httpx.TransportError as exc:
            raise BackendUnavailable(f"{url} broke off: {type(exc).__name__}: {exc}") from exc

    async def aclose(self) -> None:
        if self._owns_client:
            await self.client.aclose()


class _Remote:
    local = False  # abandoned by the planner when it would make a plan late

    def __init__(
        self,
        base_url: str | InferenceClient,
        timeout_s: float = 5.0,
        client: httpx.AsyncClient | None = None,
        backend: str | None = None,
    ) -> None:
        self.client = (
            base_url
            if isinstance(base_url, InferenceClient)
            else InferenceClient(base_url, timeout_s, client=client, backend=backend)
        )

    async def aclose(self) -> None:
        await self.client.aclose()


class HttpProposer(_Remote):
    """Proposer over POST /v1/propose: `HttpProposer(url, timeout_s=...)`."""

    name = "http"

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        resp = await self.client.post("/v1/propose", request, ProposeResponse)
        if len(resp.sequences) + resp.dropped != request.k or any(
            len(s.actions) != request.h for s in resp.sequences
        ):
            raise BackendUnavailable("the inference service returned the wrong number of actions")
        return resp

    async def propose_stream(self, request: ProposeRequest) -> AsyncGenerator[StreamEvent, None]:
        """POST /v1/propose/stream: each action as soon as it is decoded, the answer last."""
        events: TypeAdapter[ProposeEvent] = _EVENTS
        async for line in self.client.stream("/v1/propose/stream", request):
            try:
                event = events.validate_json(line)
            except ValidationError as exc:
                raise BackendUnavailable("the inference service sent an invalid event") from exc
            if isinstance(event, ProposeErrorEvent):
                raise BackendUnavailable(f"the proposer failed mid-stream: {event.detail}")
            yield event


class HttpDetector(_Remote):
    """Detector over POST /v1/detect: `HttpDetector(url, timeout_s=...)`."""

    name = "http"

    async def detect(self, request: DetectRequest) -> DetectResponse:
        return await self.client.post("/v1/detect", request, DetectResponse)
