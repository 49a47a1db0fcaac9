"""One Settings object for every service, read from FORESIGHT_* environment variables.

Each process builds it once at start-up (`Settings()`) and hands it to what it creates.
Secrets (the Redis URL's password, auth tokens, the OpenAI API key) can come from files
instead of the environment (`*_file` settings), and are left out of the Settings' repr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, get_args

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

# The Redis key prefix and pool both sides share unless told otherwise (QueueKeys, workers).
DEFAULT_REDIS_PREFIX = "foresight"
DEFAULT_REDIS_POOL = "sim"

# The backend names, once: the registries, the CLI and the settings all read these.
# The embedded proposers run in any process (services/policies/embedded.py builds them).
EmbeddedProposer = Literal["heuristic", "looking"]
ProposerBackend = Literal[EmbeddedProposer, "transformers", "vllm"]
DetectorBackend = Literal["oracle", "detr"]
PROPOSER_BACKENDS: tuple[str, ...] = get_args(ProposerBackend)
DETECTOR_BACKENDS: tuple[str, ...] = get_args(DetectorBackend)
EMBEDDED_PROPOSERS: tuple[str, ...] = get_args(EmbeddedProposer)


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="FORESIGHT_", extra="ignore")

    # planner
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    executor: Literal["local", "redis"] = "local"
    local_workers: int = Field(2, ge=0, le=64, description="0 = run rollouts in-process")
    redis_url: str = Field("redis://127.0.0.1:6379/0", repr=False)
    redis_url_file: Path | None = Field(
        None, description="a file holding the Redis URL (wins over redis_url), e.g. a secret"
    )
    redis_pool: str = Field(DEFAULT_REDIS_POOL, min_length=1, max_length=64)
    redis_prefix: str = Field(
        DEFAULT_REDIS_PREFIX,
        min_length=1,
        max_length=64,
        description="key prefix of planner and workers",
    )
    redis_fallback_local: bool = False
    candidates_per_job: int = Field(1, ge=1, le=64)
    # The planner's sources (where it gets proposals and detections), not to be confused with
    # the inference service's `proposer_backend` / `detector_backend` (which model it runs).
    proposer: Literal[EmbeddedProposer, "http", "openai"] = Field(
        "heuristic",
        description="the planner's proposer: in process (heuristic, or looking: it reads the "
        "frames), the inference service, or OpenAI-style",
    )
    detector: Literal["oracle", "http"] = Field(
        "oracle", description="the planner's detector: in process, or the inference service"
    )
    inference_url: str = "http://127.0.0.1:8001"
    inference_timeout_s: float = Field(5.0, gt=0)
    inference_fallback: bool = True
    stream_proposals: bool = Field(
        True, description="feed rollouts each action as a remote proposer decodes it"
    )
    overlap_perception: bool = Field(
        True, description="run a remote detector beside the proposer, not before it"
    )
    inference_token: str | None = Field(
        None, repr=False, description="bearer token the planner sends to the inference service"
    )
    # proposer=openai: any OpenAI-compatible chat-completions server (docs/openai.md)
    openai_base_url: str | None = Field(  # not in the repr: a URL may carry credentials
        None, pattern=r"^https?://", repr=False, description="its API root: http://vllm:8000/v1"
    )
    openai_model: str | None = Field(None, min_length=1, description="the served model's name")
    openai_api_key: str | None = Field(None, repr=False, description="sent as a bearer token")
    openai_api_key_file: Path | None = Field(
        None, description="a file holding the API key (wins over openai_api_key)"
    )
    openai_structured: Literal["vllm", "sglang", "json_schema", "none"] = Field(
        "vllm",
        description="how the action grammar is imposed: vLLM's or SGLang's regex parameter, "
        "a JSON-schema response_format, or not at all (every answer is parsed strictly)",
    )
    openai_logprobs: bool = Field(True, description="ask for log-probabilities (off: none given)")
    openai_samples_per_request: int = Field(
        64, ge=1, le=64, description="n per request; 1 for servers that ignore n"
    )
    openai_timeout_s: float = Field(10.0, gt=0, le=300)
    max_body_bytes: int = Field(8 * 1024 * 1024, ge=1024)
    body_read_timeout_s: float = Field(
        10.0, gt=0, le=300, description="a request body must arrive within this (else 408)"
    )
    max_inflight_plans: int = Field(
        64,
        ge=0,
        le=100_000,
        description="plans admitted at once, waiting or served; more "
        "get 503 at once (0 = no limit)",
    )
    plan_concurrency: int = Field(
        8,
        ge=1,
        le=1024,
        description="plans served at once; the others wait in arrival "
        "order and get 503 as soon as they could no longer finish by their deadline",
    )
    keepalive_s: float = Field(
        30.0,
        gt=0,
        le=3600,
        description="idle HTTP connections are kept this long (clients "
        "should keep theirs shorter, as httpx's 5 s default does)",
    )
    prewarm_scenes: bool = Field(
        True,
        description="build every scene's free-space grid at start-up (~0.6 s per "
        "process), not on the first plan that needs it",
    )
    rollout_memory_mb: int = Field(
        2048, ge=0, description="address-space limit of each local rollout process (0 = none)"
    )
    rollout_overrun_kill_s: float = Field(
        1.0, gt=0, description="a rollout process this far past its plan's deadline is killed"
    )
    ui: bool = Field(False, description="serve the live viewer at /ui (foresight serve --ui)")
    ui_ring: int = Field(
        512, ge=1, le=100_000, description="recent plans the viewer keeps (a ring, all episodes)"
    )

    # both services
    auth_tokens: str = Field(
        "", repr=False, description="comma-separated bearer tokens; empty = auth off"
    )
    auth_tokens_file: Path | None = Field(
        None, description="a file with one bearer token per line (added to auth_tokens)"
    )

    # inference service
    inference_host: str = "127.0.0.1"
    inference_port: int = Field(8001, ge=0, le=65535)
    proposer_backend: ProposerBackend = Field(
        "heuristic", description="the model the inference service proposes with"
    )
    detector_backend: DetectorBackend = Field(
        "oracle", description="the model the inference service detects with"
    )
    llava_path: str | None = None
    detr_path: str | None = None
    device: str = "auto"

    # load tests: stage costs of a GPU box added as real waits (services/common/cost_profile.py)
    profile: str | None = Field(
        None, description="a bundled cost profile (paper-a6000, h100-sxm) or a JSON file"
    )

    # simulator worker
    worker_backend: Literal["embedded", "ai2thor"] = "embedded"
    worker_concurrency: int = Field(1, ge=1, le=64)
    thor_executable: str | None = Field(
        None, description="local_executable_path for ai2thor; unset = foresight-thor"
    )
    thor_platform: str | None = Field(None, description="e.g. CloudRendering on a GPU box")

    log_level: str = Field("INFO", pattern="(?i)^(critical|error|warning|info|debug)$")

    @model_validator(mode="after")
    def _secrets_from_files(self) -> Settings:
        if self.redis_url_file is not None:
            self.redis_url = _read_secret(self.redis_url_file, "redis_url_file")
        _check_redis_scheme(self.redis_url)
        if self.openai_api_key_file is not None:
            self.openai_api_key = _read_secret(self.openai_api_key_file, "openai_api_key_file")
        if self.proposer == "openai" and not (self.openai_base_url and self.openai_model):
            raise ValueError(
                "proposer 'openai' needs FORESIGHT_OPENAI_BASE_URL and FORESIGHT_OPENAI_MODEL"
            )
        return self

    @field_validator("redis_url")
    @classmethod
    def _redis_scheme(cls, v: str) -> str:
        return _check_redis_scheme(v)

    def tokens(self) -> tuple[str, ...]:
        """The configured bearer tokens (empty: auth is off)."""
        found = [t.strip() for t in self.auth_tokens.split(",")]
        if self.auth_tokens_file is not None:
            text = _read_secret(self.auth_tokens_file, "auth_tokens_file")
            found += [line.strip() for line in text.splitlines()]
        return tuple(dict.fromkeys(t for t in found if t))


def _check_redis_scheme(v: str) -> str:
    if not v.startswith(("redis://", "rediss://", "unix://")):
        # The value itself is not shown: it may hold a password.
        raise ValueError("redis_url must start with redis://, rediss:// or unix://")
    return v


def _read_secret(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8").strip()
    except OSError as exc:
        raise ValueError(f"{what}: cannot read {path}: {exc.strerror}") from None
