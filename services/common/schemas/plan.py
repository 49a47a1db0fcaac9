"""POST /plan: the request an agent sends at every step and the answer it gets.

The planner keeps no state between requests: the client sends back, at the next step, the
response's `belief` as `memory` and its own step (`position`, `rotation`, `action`) appended
to `history`. `clients.agent.loop.run_episode` does exactly that.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Literal

from pydantic import Field, StrictBool, model_validator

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
from services.common.schemas.inference import (
    DEFAULT_TEMPERATURE,
    DEFAULT_TOP_P,
    GREEDY_TEMPERATURE,
)
from services.common.schemas.rollout import SceneRef

SERVICE_VERSION = "0.2.0"
# A step plan older than this is worthless; the queue janitor's 30 s idle limit stays above it.
MAX_DEADLINE_MS = 20_000.0
# Reading and checking a large request alone can take milliseconds: a shorter deadline could
# only ever be answered late.
MIN_DEADLINE_MS = 50.0
MAX_K = 64
MAX_H = 20
# What the rollouts know of the static scene (docs/planner.md, "Belief"): "perceived" the floor
# plan (walls) and the furniture seen so far (a deployed agent's map); "full" the whole layout.
BeliefMode = Literal["perceived", "full"]
DEFAULT_BELIEF: BeliefMode = "perceived"


class Method(StrEnum):
    COUNTERFACTUAL = "counterfactual"
    GREEDY = "greedy"
    RANDOM = "random"
    MCTS = "mcts"
    HEURISTIC_ONLY = "heuristic_only"


class Degraded(StrEnum):
    """Why an answer is less than it should be (it is still the best the planner had)."""

    ROLLOUT_DEADLINE = "rollout_deadline"  # some rollouts missed the deadline
    ROLLOUT_FAILED = "rollout_failed"  # a rollout process died or failed; it was replaced
    INVALID_ROLLOUT_REPLY = "invalid_rollout_reply"  # a worker sent a reply that failed checks
    QUEUE_FALLBACK_LOCAL = "queue_fallback_local"  # Redis was down; simulated on the planner
    NO_ROLLOUTS = "no_rollouts"  # nothing was simulated: the choice is the proposer's alone
    PROPOSER_FALLBACK = "proposer_fallback"  # the remote proposer failed: heuristic used
    PROPOSER_STREAM_BROKEN = "proposer_stream_broken"  # only the complete candidates are here
    DETECTOR_FALLBACK = "detector_fallback"  # the remote detector failed: oracle used
    # The proposer gave no log-probabilities: S leaves out its likelihood term.
    LIKELIHOOD_UNAVAILABLE = "likelihood_unavailable"
    # Some samples were not H actions of the grammar: fewer candidates (proposals_dropped).
    PROPOSALS_DROPPED = "proposals_dropped"


class Warning(StrEnum):
    """What the planner noticed about the agent (the answer is not degraded by it)."""

    BOXED_IN = "boxed_in"  # no simulated candidate moves the agent: every move is blocked
    NO_PROGRESS = "no_progress"  # the history shows the agent within 0.5 m for 10+ steps


_WEIGHT = Annotated[float, Field(ge=0.0, le=100.0, allow_inf_nan=False, strict=True)]


class Weights(WireModel):
    """S = -w1*collision + w2*goal_progress + w3*action_likelihood + w4*exploration.

    Each term is normalised to about [0, 1] (docs/planner.md); the weights are unitless.
    """

    collision: _WEIGHT = Field(1.5, description="w1, on the mean collision severity per action")
    goal: _WEIGHT = Field(1.0, description="w2, on the actions to the goal saved per action")
    likelihood: _WEIGHT = Field(0.3, description="w3, on exp(mean log-prob)")
    exploration: _WEIGHT = Field(0.1, description="w4, on the fraction of new 0.5 m cells")


class Observation(WireModel):
    image_b64: str | None = Field(
        None,
        description="the agent's RGB frame, PNG or JPEG, base64 (bodies over the limit: 413)",
    )
    depth_b64: str | None = Field(
        None, description="planar depth for the frame: float32 .npy, base64, metres"
    )
    detections: list[Detection] | None = Field(
        None,
        max_length=256,
        description="the agent's own detections; given, the planner runs no detector",
    )
    fov_deg: Annotated[float, Field(gt=1.0, lt=179.0, allow_inf_nan=False, strict=True)] = Field(
        90.0, description="the camera's vertical field of view, degrees"
    )


class PlanRequest(WireModel):
    episode_id: str = Field(
        "adhoc", min_length=1, max_length=200, description="groups the steps of one episode"
    )
    scene: SceneRef
    goal: Goal
    state: AgentPose
    observation: Observation = Field(default_factory=Observation)
    memory: list[BelievedObject] = Field(
        default_factory=list,
        max_length=256,
        description="the previous response's `belief`, sent back unchanged (empty at step 0); "
        "its furniture entries are the fixtures seen so far (ids of the scene's fixtures, 422 "
        "otherwise)",
    )
    belief: BeliefMode = Field(
        DEFAULT_BELIEF,
        description="what the rollouts know of the static scene: 'perceived', the floor plan "
        "(walls) and the furniture seen so far, as a deployed agent knows it; 'full', every "
        "wall and piece of furniture of the layout (an oracle map)",
    )
    history: list[HistoryStep] = Field(
        default_factory=list,
        max_length=200,
        description="the agent's earlier steps, oldest first (the planner reads the last 50)",
    )
    method: Method = Field(Method.COUNTERFACTUAL, description="the planning method")
    k: Annotated[Int, Field(ge=1, le=MAX_K, alias="K")] = Field(
        10, description="candidate sequences to propose (and simulate); mcts: its rollouts"
    )
    h: Annotated[Int, Field(ge=1, le=MAX_H, alias="H")] = Field(
        5, description="actions per candidate (the simulation horizon)"
    )
    weights: Weights = Field(default_factory=Weights)
    avoid_first_collision: StrictBool = Field(
        True,
        description="with w1 > 0, never choose a candidate whose first action (the one the "
        "agent takes) is predicted to collide while another's first action is predicted free; "
        "false: the score alone decides (counterfactual and heuristic_only)",
    )
    temperature: (
        Annotated[float, Field(ge=0.0, le=2.0, allow_inf_nan=False, strict=True)] | None
    ) = Field(
        None,
        description=(
            f"sampling temperature; default: the method's ({DEFAULT_TEMPERATURE},"
            f" greedy {GREEDY_TEMPERATURE})"
        ),
    )
    top_p: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False, strict=True)] | None = Field(
        None, description=f"nucleus sampling mass; default {DEFAULT_TOP_P}"
    )
    seed: Seed = 0
    deadline_ms: Annotated[
        float, Field(ge=MIN_DEADLINE_MS, le=MAX_DEADLINE_MS, allow_inf_nan=False, strict=True)
    ] = Field(
        2000.0,
        description="milliseconds from the request's arrival to its answer; the planner "
        "answers with what it has by then (flagged), or 503 if it could not start in time",
    )

    model_config = WireModel.model_config | {"populate_by_name": True}

    @model_validator(mode="after")
    def _image_size(self) -> PlanRequest:
        img = self.observation.image_b64
        if img is not None and len(img) > MAX_IMAGE_B64_CHARS:
            # Raised as a plain ValueError; the app turns oversize bodies into 413 before this.
            raise ValueError(f"observation.image_b64 exceeds {MAX_IMAGE_B64_CHARS} characters")
        return self


class TrajectorySummary(WireModel):
    collisions: int = Field(description="blocked actions in the rollout")
    collision_severity: float = Field(description="sum of their severities (1.0, 0.5 or 0.2)")
    goal_distance_start_m: float = Field(description="geodesic metres to the goal; -1: unknown")
    goal_distance_end_m: float = Field(description="the same after the last action; -1: unknown")
    final_pose: tuple[float, float, float, float] = Field(
        description="(x m, z m, rotation deg, horizon deg) after the last action"
    )
    first_collision_step: int | None = Field(
        None, description="the first blocked action (0: the one to take now); null: none"
    )
    first_collision_severity: float | None = Field(
        None, description="that collision's severity (1.0 wall, 0.5 furniture, 0.2 small)"
    )


class ScoreTerms(WireModel):
    collision: float = Field(description="mean collision severity per action, 0..1")
    goal_progress: float = Field(description="actions to the goal saved per action, -1..1 (+1)")
    likelihood: float | None = Field(
        description="exp(mean log-prob of the actions), 0..1; null when the proposer gave no "
        "log-probabilities, and then left out of the score"
    )
    exploration: float = Field(description="fraction of the rollout's 0.5 m cells not yet seen")


class CandidateOut(WireModel):
    actions: list[Action] = Field(description="the proposed action sequence (H actions)")
    logprob: float | None = Field(
        description="the proposer's log-likelihood of the whole sequence (null: none given)"
    )
    terms: ScoreTerms | None = Field(None, description="absent when not simulated")
    score: float | None = Field(None, description="the weighted score S; absent if not simulated")
    outcome: TrajectorySummary | None = Field(None, description="its rollout, when simulated")
    simulated: bool = Field(False, description="whether a rollout of it arrived in time")


class Timing(WireModel):
    """Milliseconds per stage. `total_ms` runs from the request's arrival to the answer."""

    queue_ms: float = Field(0.0, description="arrival to the start of planning (read, checks)")
    perceive_ms: float = Field(0.0, description="detection and belief update")
    propose_ms: float = Field(0.0, description="the proposer's K candidates")
    simulate_ms: float = Field(0.0, description="the rollouts")
    score_ms: float = Field(0.0, description="scoring and the choice")
    total_ms: float = Field(0.0, description="all of it, queue included")


class PlanResponse(WireModel):
    action: Action = Field(description="the action to take now")
    sequence: list[Action] = Field(description="the chosen candidate, `action` first")
    score: float | None = Field(description="its score S (null when nothing was simulated)")
    candidates: list[CandidateOut] = Field(description="all K proposals, scored where simulated")
    chosen: int = Field(description="index of the chosen candidate in `candidates`")
    belief: list[BelievedObject] = Field(
        description="the objects believed now and the fixtures seen so far (furniture types, "
        "the layout's ids): send them back as `memory` at the next step"
    )
    timing: Timing
    degraded: list[Degraded] = Field(
        default_factory=list, description="why this answer is less than it should be"
    )
    warnings: list[Warning] = Field(
        default_factory=list, description="what the planner noticed about the agent"
    )
    method: Method
    rollouts: int = Field(0, description="rollouts simulated for this answer")
    proposals_dropped: int = Field(
        0, description="proposer samples that failed the action grammar and were left out"
    )
    version: str = Field(SERVICE_VERSION, description="the planner's API version")
