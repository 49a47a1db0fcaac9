"""Messages of the inference service: /v1/propose and /v1/detect."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from services.common.actions import Action
from services.common.schemas.base import (
    MAX_IMAGE_B64_CHARS,
    AgentPose,
    BelievedObject,
    Detection,
    Goal,
    HistoryStep,
    Int,
    Seed,
    WireModel,
)
from services.common.schemas.rollout import SceneRef

# Sampling defaults of every proposer call and of the planning methods that sample.
DEFAULT_TEMPERATURE = 0.7
DEFAULT_TOP_P = 0.9
GREEDY_TEMPERATURE = 0.2  # the greedy chain-of-thought baseline

_Temperature = Annotated[float, Field(ge=0.0, le=2.0, allow_inf_nan=False, strict=True)]
_TopP = Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False, strict=True)]


class ProposeRequest(WireModel):
    image_b64: str | None = Field(
        None, max_length=MAX_IMAGE_B64_CHARS, description="the agent's RGB frame, PNG/JPEG base64"
    )
    depth_b64: str | None = Field(
        None,
        max_length=MAX_IMAGE_B64_CHARS * 2,
        description="planar depth in metres for the frame: base64 of a float32 .npy array, HxW "
        "(the `looking` proposer reads it; the language models ignore it)",
    )
    fov_deg: Annotated[float, Field(gt=1.0, lt=179.0, allow_inf_nan=False, strict=True)] = Field(
        90.0, description="the camera's vertical field of view, degrees"
    )
    state: AgentPose
    goal: Goal
    objects: list[BelievedObject] = Field(
        default_factory=list, max_length=256, description="the planner's belief"
    )
    goal_object_id: str | None = Field(
        None, max_length=200, description="which of `objects` the planner takes for the goal"
    )
    history: list[HistoryStep] = Field(
        default_factory=list, max_length=64, description="the agent's recent steps, oldest first"
    )
    k: Annotated[Int, Field(ge=1, le=64)] = Field(10, description="sequences to sample")
    h: Annotated[Int, Field(ge=1, le=20)] = Field(5, description="actions per sequence")
    temperature: _Temperature = Field(
        DEFAULT_TEMPERATURE, description="sampling temperature (0 = greedy)"
    )
    top_p: _TopP = Field(DEFAULT_TOP_P, description="nucleus sampling mass")
    seed: Seed = 0


class ProposedSequence(WireModel):
    actions: list[Action] = Field(description="exactly h actions of the action grammar")
    logprob: float | None = Field(
        description="sum of the per-action log-probabilities; null when the model server "
        "gave none (see ProposeResponse.likelihood_available)"
    )
    mean_logprob: float | None = Field(description="logprob / number of actions; null likewise")
    text: str = Field("", description="the model's raw text for it (empty for the heuristic)")


class ProposeResponse(WireModel):
    sequences: list[ProposedSequence] = Field(
        description="k sequences, in sampling order, less the `dropped` ones"
    )
    dropped: Annotated[Int, Field(ge=0)] = Field(
        0, description="samples that were not exactly h actions of the grammar, left out"
    )
    likelihood_available: bool = Field(
        True, description="false when the model gave no log-probabilities (logprob is null)"
    )
    backend: str = Field(
        description="the backend that answered: heuristic, transformers, vllm, openai"
    )
    model: str = Field(description="the model's name")
    prompt_version: str | None = Field(None, description="version of the prompt template")
    elapsed_ms: float = Field(0.0, description="time the backend spent, milliseconds")


_FOCAL = Annotated[float, Field(gt=0.0, le=1e5, allow_inf_nan=False, strict=True)]
_CENTRE = Annotated[float, Field(ge=-1e5, le=1e5, allow_inf_nan=False, strict=True)]


class Intrinsics(WireModel):
    """A pinhole camera, pixels."""

    fx: _FOCAL = Field(description="focal length along x, pixels")
    fy: _FOCAL = Field(description="focal length along y, pixels")
    cx: _CENTRE = Field(description="principal point x, pixels")
    cy: _CENTRE = Field(description="principal point y, pixels")


class DetectRequest(WireModel):
    image_b64: str = Field(
        max_length=MAX_IMAGE_B64_CHARS, description="the RGB frame, PNG/JPEG base64"
    )
    depth_b64: str | None = Field(
        None,
        max_length=MAX_IMAGE_B64_CHARS * 2,
        description="planar depth in metres: base64 of a float32 .npy array, HxW",
    )
    intrinsics: Intrinsics | None = Field(
        None, description="the camera; default: a pinhole camera of `fov_deg`"
    )
    fov_deg: Annotated[float, Field(gt=1.0, lt=179.0, allow_inf_nan=False, strict=True)] = Field(
        90.0, description="vertical field of view, degrees"
    )
    pose: AgentPose | None = Field(None, description="where the camera was: needed for 3-D")
    score_threshold: Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False, strict=True)] = (
        Field(0.5, description="detections below this confidence are dropped")
    )
    scene: SceneRef | None = Field(
        None, description="the embedded scene; needed only by the oracle detector"
    )
    seed: Seed = 0


class DetectResponse(WireModel):
    detections: list[Detection] = Field(description="over the score threshold, after NMS")
    backend: str = Field(description="the backend that answered: oracle, detr")
    model: str = Field(description="the model's name")
    elapsed_ms: float = Field(0.0, description="time the backend spent, milliseconds")


class ProposeActionEvent(WireModel):
    """One action of one sequence, as soon as it is decoded (POST /v1/propose/stream)."""

    type: Literal["action"] = "action"
    index: int = Field(ge=0, lt=64, description="which of the k sequences")
    step: int = Field(ge=0, lt=20, description="its position in the sequence (0 = first)")
    action: Action
    logprob: float = Field(description="the action's log-probability")


class ProposeDoneEvent(WireModel):
    """The last line of a stream: the whole answer, as /v1/propose would have given it."""

    type: Literal["done"] = "done"
    response: ProposeResponse


class ProposeErrorEvent(WireModel):
    """A failure after the stream started (the status line was already sent)."""

    type: Literal["error"] = "error"
    error: str = Field(description="a stable code, as ErrorBody.type")
    detail: str


ProposeEvent = Annotated[
    ProposeActionEvent | ProposeDoneEvent | ProposeErrorEvent, Field(discriminator="type")
]
