"""Rollout jobs and their results: what the planner sends to simulator workers and gets back."""

from __future__ import annotations

from typing import Annotated, Final

from pydantic import Field

from services.common.actions import Action
from services.common.schemas.base import AgentPose, BelievedObject, Goal, WireModel

# The exploration grid: a trajectory reports its cells (floor(x / size), floor(z / size)) and the
# planner compares them with the cells of the agent's history, so both sides use this one size.
EXPLORATION_CELL_M: Final = 0.5


class SceneRef(WireModel):
    name: str = Field(
        min_length=1, max_length=64, description="an embedded scene, e.g. 'FloorPlan201'"
    )
    placement_seed: Annotated[int, Field(ge=0, le=1_000_000, strict=True)] = Field(
        0, description="which placement of the scene's objects (the paper uses 0-4)"
    )


class Belief(WireModel):
    """What the planner simulates from: the agent, the objects it believes in, the static map.

    The static layout is not sent: every process regenerates it from the scene name, and
    keeps of it the walls and the fixtures named in `known_fixtures` (all of it when None).
    """

    scene: SceneRef
    agent: AgentPose
    objects: list[BelievedObject] = Field(default_factory=list, max_length=256)
    goal: Goal
    goal_object_id: str | None = Field(None, description="the believed goal instance, if any")
    known_fixtures: list[Annotated[str, Field(min_length=1, max_length=200)]] | None = Field(
        None,
        max_length=256,
        description="the layout's fixture ids the agent has seen, sorted: the rollouts block "
        "on the walls and these only; None: on the whole layout (belief 'full')",
    )


class CandidateSpec(WireModel):
    index: Annotated[int, Field(ge=0, lt=4096)]
    actions: list[Action] = Field(min_length=1, max_length=20)


class RolloutJob(WireModel):
    request_id: str = Field(min_length=1, max_length=100)
    candidates: list[CandidateSpec] = Field(min_length=1, max_length=64)
    seed: Annotated[int, Field(ge=0, lt=2**63)]
    deadline_unix_ms: float
    stream_h: int | None = Field(
        None,
        ge=1,
        le=20,
        description="a streamed job: one candidate whose further actions arrive on the "
        "plan's action list (QueueKeys.actions) until it has stream_h of them",
    )


class CollisionEvent(WireModel):
    step: int
    object_id: str
    object_type: str
    severity: float


class GraspEvent(WireModel):
    step: int
    object_id: str
    success: bool


class DropEvent(WireModel):
    step: int
    object_id: str


class Trajectory(WireModel):
    """The simulated outcome of one candidate. Per-step lists have H+1 entries (start first)."""

    index: int
    poses: list[tuple[float, float, float, float]] = Field(
        description="(x, z, rotation, horizon) at the start and after every action"
    )
    action_success: list[bool]
    collisions: list[CollisionEvent]
    goal_distance_m: list[float] | None = Field(
        None, description="geodesic distance to the believed goal; None while it is unknown"
    )
    actions_to_goal: tuple[float, float] | None = Field(
        None, description="estimated actions to the goal at the start and at the end"
    )
    grasps: list[GraspEvent] = Field(default_factory=list)
    drops: list[DropEvent] = Field(default_factory=list)
    holding_goal: bool = False
    cells_visited: list[tuple[int, int]] = Field(
        default_factory=list,
        description=f"the {EXPLORATION_CELL_M} m floor cells the rollout passed, first visit order",
    )


class RolloutReply(WireModel):
    request_id: str
    worker: str
    trajectories: list[Trajectory]
    elapsed_ms: float
