"""One Settings object for every service, read from FORESIGHT_* environment variables.

Each process builds it once at start-up (`Settings()`) and hands it to what it creates.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="FORESIGHT_", extra="ignore")

    # planner
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    executor: Literal["local", "redis"] = "local"
    local_workers: int = Field(2, ge=0, le=64, description="0 = run rollouts in-process")
    redis_url: str = "redis://127.0.0.1:6379/0"
    redis_pool: str = Field("sim", min_length=1, max_length=64)
    redis_prefix: str = Field(
        "foresight", min_length=1, max_length=64, description="key prefix of planner and workers"
    )
    redis_fallback_local: bool = False
    candidates_per_job: int = Field(1, ge=1, le=64)
    proposer: Literal["heuristic", "http"] = "heuristic"
    detector: Literal["oracle", "http"] = "oracle"
    inference_url: str = "http://127.0.0.1:8001"
    inference_timeout_s: float = Field(5.0, gt=0)
    inference_fallback: bool = True
    max_body_bytes: int = Field(8 * 1024 * 1024, ge=1024)

    # inference service
    inference_host: str = "127.0.0.1"
    inference_port: int = Field(8001, ge=0, le=65535)
    proposer_backend: Literal["heuristic", "transformers", "vllm"] = "heuristic"
    detector_backend: Literal["oracle", "detr"] = "oracle"
    llava_path: str | None = None
    detr_path: str | None = None
    device: str = "auto"

    # simulator worker
    worker_backend: Literal["embedded", "ai2thor"] = "embedded"
    worker_concurrency: int = Field(1, ge=1, le=64)
    thor_executable: str | None = Field(
        None, description="local_executable_path for ai2thor; unset = foresight-thor"
    )
    thor_platform: str | None = Field(None, description="e.g. CloudRendering on a GPU box")

    log_level: str = "INFO"

    @field_validator("redis_url")
    @classmethod
    def _redis_scheme(cls, v: str) -> str:
        if not v.startswith(("redis://", "rediss://", "unix://")):
            raise ValueError("redis_url must start with redis://, rediss:// or unix://")
        return v
