"""Messages of the inference service: /v1/propose and /v1/detect."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from services.common.actions import Action
from services.common.schemas.base import (
    MAX_IMAGE_B64_CHARS,
    AgentPose,
    BelievedObject,
    Detection,
    Goal,
    HistoryStep,
    WireModel,
)
from services.common.schemas.rollout import SceneRef


class ProposeRequest(WireModel):
    image_b64: str | None = Field(None, max_length=MAX_IMAGE_B64_CHARS)
    state: AgentPose
    goal: Goal
    objects: list[BelievedObject] = Field(default_factory=list, max_length=256)
    goal_object_id: str | None = Field(
        None, max_length=200, description="which of `objects` the planner takes for the goal"
    )
    history: list[HistoryStep] = Field(default_factory=list, max_length=64)
    k: Annotated[int, Field(ge=1, le=64)] = 10
    h: Annotated[int, Field(ge=1, le=20)] = 5
    temperature: Annotated[float, Field(ge=0.0, le=2.0)] = 0.7
    top_p: Annotated[float, Field(gt=0.0, le=1.0)] = 0.9
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0


class ProposedSequence(WireModel):
    actions: list[Action]
    logprob: float = Field(description="sum of the per-action log-probabilities")
    mean_logprob: float = Field(description="logprob / number of actions")
    text: str = ""


class ProposeResponse(WireModel):
    sequences: list[ProposedSequence]
    backend: str
    model: str
    prompt_version: str | None = None
    elapsed_ms: float = 0.0


class Intrinsics(WireModel):
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float


class DetectRequest(WireModel):
    image_b64: str = Field(max_length=MAX_IMAGE_B64_CHARS)
    depth_b64: str | None = Field(
        None,
        max_length=MAX_IMAGE_B64_CHARS * 2,
        description="planar depth in metres: base64 of a float32 .npy array, HxW",
    )
    intrinsics: Intrinsics | None = None
    fov_deg: Annotated[float, Field(gt=1.0, lt=179.0)] = 90.0
    pose: AgentPose | None = None
    score_threshold: Annotated[float, Field(ge=0.0, le=1.0)] = 0.5
    scene: SceneRef | None = Field(
        None, description="the embedded scene; needed only by the oracle detector"
    )
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0


class DetectResponse(WireModel):
    detections: list[Detection]
    backend: str
    model: str
    elapsed_ms: float = 0.0
