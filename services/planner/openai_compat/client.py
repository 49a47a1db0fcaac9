"""POST /chat/completions with the planner's failure rules.

- no answer in time, no connection, 5xx, 408 and 429 (rate limits): BackendUnavailable, so
  the planner falls back to the heuristic and flags `proposer_fallback`;
- 401/403 (the API key), and any other 4xx (an unknown model, a parameter the server does
  not take): RemoteRequestError, answered 502 naming this proposer, because falling back
  would hide a misconfiguration behind a flag;
- an answer that is not a chat completion: BackendUnavailable.

The API key travels only in the Authorization header: it is not in this object's repr, and is
cut out of any error text a server echoes back.
"""

from __future__ import annotations

import httpx
from pydantic import ValidationError

from services.common.contracts import BackendUnavailable
from services.planner.openai_compat.wire import ChatCompletion, error_message
from services.planner.remote import RemoteRequestError

_OUTAGES = frozenset({408, 429})


class ChatCompletionsClient:
    """One pooled AsyncClient for `{base_url}/chat/completions`; `client` may be injected."""

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        api_key: str | None = None,
        timeout_s: float = 10.0,
        client: httpx.AsyncClient | None = None,
    ) -> None:
        self.url = base_url.rstrip("/") + "/chat/completions"
        self.model = model
        # Named in errors and logs without any credentials a URL may carry.
        self.shown_url = str(httpx.URL(base_url).copy_with(username=None, password=None))
        self.label = f"the OpenAI-compatible proposer at {self.shown_url} (model {model})"
        self.timeout = httpx.Timeout(timeout_s, connect=min(timeout_s, 2.0))
        self._owns_client = client is None
        self.client = client if client is not None else httpx.AsyncClient(timeout=self.timeout)
        self._secret = api_key or None
        self._headers = {"content-type": "application/json"}
        if api_key:
            self._headers["authorization"] = f"Bearer {api_key}"

    def __repr__(self) -> str:
        return f"ChatCompletionsClient(base_url={self.shown_url!r}, model={self.model!r})"

    async def complete(self, body: dict[str, object]) -> ChatCompletion:
        try:
            resp = await self.client.post(
                self.url,
                json={"model": self.model, **body},
                headers=self._headers,
                timeout=self.timeout,
            )
        except httpx.TimeoutException as exc:
            raise BackendUnavailable(f"{self.label} timed out after {self.timeout.read}s") from exc
        except httpx.TransportError as exc:
            raise BackendUnavailable(
                f"{self.label} unreachable: {type(exc).__name__}: {self._redact(str(exc))}"
            ) from exc
        status = resp.status_code
        if status in (401, 403):
            raise RemoteRequestError(
                status, "the API key was refused (FORESIGHT_OPENAI_API_KEY)", backend=self.label
            )
        if status >= 400:
            detail = self._redact(error_message(resp.content))
            if status >= 500 or status in _OUTAGES:
                raise BackendUnavailable(f"{self.label} answered {status}: {detail}")
            raise RemoteRequestError(status, detail, backend=self.label)
        try:
            return ChatCompletion.model_validate_json(resp.content)
        except ValidationError as exc:
            raise BackendUnavailable(f"{self.label} sent no chat completion") from exc

    def _redact(self, text: str) -> str:
        return text.replace(self._secret, "***") if self._secret else text

    async def aclose(self) -> None:
        if self._owns_client:
            await self.client.aclose()
