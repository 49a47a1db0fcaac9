"""POST /plan: the request an agent sends at every step and the answer it gets."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated

from pydantic import Field, model_validator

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

SERVICE_VERSION = "0.1.0"
# A step plan older than this is worthless; the queue janitor's 30 s idle limit stays above it.
MAX_DEADLINE_MS = 20_000.0


class Method(StrEnum):
    COUNTERFACTUAL = "counterfactual"
    GREEDY = "greedy"
    RANDOM = "random"
    MCTS = "mcts"
    HEURISTIC_ONLY = "heuristic_only"


class Weights(WireModel):
    """S = -w1*collision + w2*goal_progress + w3*action_likelihood + w4*exploration."""

    collision: Annotated[float, Field(ge=0.0, le=100.0)] = 1.5
    goal: Annotated[float, Field(ge=0.0, le=100.0)] = 1.0
    likelihood: Annotated[float, Field(ge=0.0, le=100.0)] = 0.3
    exploration: Annotated[float, Field(ge=0.0, le=100.0)] = 0.1


class Observation(WireModel):
    image_b64: str | None = Field(
        None,
        description="PNG or JPEG, base64; bodies over the documented limit get 413",
    )
    depth_b64: str | None = Field(None, description="float32 .npy, base64, metres")
    detections: list[Detection] | None = Field(None, max_length=256)
    fov_deg: Annotated[float, Field(gt=1.0, lt=179.0)] = 90.0


class PlanRequest(WireModel):
    episode_id: str = Field("adhoc", min_length=1, max_length=200)
    scene: SceneRef
    goal: Goal
    state: AgentPose
    observation: Observation = Field(default_factory=Observation)
    memory: list[BelievedObject] = Field(
        default_factory=list,
        max_length=256,
        description="objects believed from earlier steps (the previous response's belief)",
    )
    history: list[HistoryStep] = Field(default_factory=list, max_length=200)
    method: Method = Method.COUNTERFACTUAL
    k: Annotated[int, Field(ge=1, le=64, alias="K")] = 10
    h: Annotated[int, Field(ge=1, le=20, alias="H")] = 5
    weights: Weights = Field(default_factory=Weights)
    temperature: Annotated[float, Field(ge=0.0, le=2.0)] | None = None
    top_p: Annotated[float, Field(gt=0.0, le=1.0)] | None = None
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    deadline_ms: Annotated[float, Field(gt=0.0, le=MAX_DEADLINE_MS)] = 2000.0

    model_config = WireModel.model_config | {"populate_by_name": True}

    @model_validator(mode="after")
    def _image_size(self) -> PlanRequest:
        img = self.observation.image_b64
        if img is not None and len(img) > MAX_IMAGE_B64_CHARS:
            # Raised as a plain ValueError; the app turns oversize bodies into 413 before this.
            raise ValueError(f"observation.image_b64 exceeds {MAX_IMAGE_B64_CHARS} characters")
        return self


class TrajectorySummary(WireModel):
    collisions: int
    collision_severity: float
    goal_distance_start_m: float
    goal_distance_end_m: float
    final_pose: tuple[float, float, float, float]


class ScoreTerms(WireModel):
    collision: float
    goal_progress: float
    likelihood: float
    exploration: float


class CandidateOut(WireModel):
    actions: list[Action]
    logprob: float
    terms: ScoreTerms | None = Field(None, description="absent when not simulated")
    score: float | None = None
    outcome: TrajectorySummary | None = None
    simulated: bool = False


class Timing(WireModel):
    perceive_ms: float = 0.0
    propose_ms: float = 0.0
    simulate_ms: float = 0.0
    score_ms: float = 0.0
    total_ms: float = 0.0


class PlanResponse(WireModel):
    action: Action
    sequence: list[Action]
    score: float | None
    candidates: list[CandidateOut]
    chosen: int
    belief: list[BelievedObject]
    timing: Timing
    degraded: list[str] = Field(
        default_factory=list,
        description="e.g. 'rollout_deadline', 'proposer_fallback', 'detector_fallback'",
    )
    method: Method
    rollouts: int = 0
    version: str = SERVICE_VERSION
