"""Shared field types and the strict base model.

Every number on the wire is finite (NaN and infinity are refused), has its unit in its
description and its range in the JSON Schema; integers and numbers are strict (`false` is not
0, `"3"` is not 3), so what a client sends is what the planner reads.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict

from services.common.actions import Action
from services.common.categories import (
    CATEGORY_TO_TYPE,
    FIXTURE_TYPES,
    OBJECT_TYPES,
    believed_type,
    object_type,
)

MAX_COORD_M = 1000.0
Finite = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Metres = Annotated[float, Strict(), Field(ge=-MAX_COORD_M, le=MAX_COORD_M, allow_inf_nan=False)]
Degrees = Annotated[float, Strict(), Field(ge=-3600.0, le=3600.0, allow_inf_nan=False)]
Probability = Annotated[float, Strict(), Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Int = Annotated[int, Strict()]
Seed = Annotated[
    int, Strict(), Field(ge=0, lt=2**63, description="random seed (same seed, same answer)")
]
ObjectType = Annotated[
    str,
    AfterValidator(object_type),
    Field(
        description="an AI2-THOR objectType or the paper's category name ('teddy bear')",
        json_schema_extra={"enum": [*OBJECT_TYPES, *CATEGORY_TO_TYPE]},
    ),
]
# What a belief or a detection may name: a goal category or a piece of furniture.
BelievedType = Annotated[
    str,
    AfterValidator(believed_type),
    Field(
        description="an AI2-THOR objectType or the paper's category name; furniture too "
        "('Sofa', 'CounterTop'): the fixtures the agent has seen",
        json_schema_extra={"enum": [*OBJECT_TYPES, *CATEGORY_TO_TYPE, *FIXTURE_TYPES]},
    ),
]
ObjectId = Annotated[
    str, Field(min_length=1, max_length=200, description="e.g. 'Apple|1.20|0.90|3.40'")
]
MAX_IMAGE_B64_CHARS = 4 * 1024 * 1024  # ~3 MiB decoded; larger bodies are refused with 413


class WireModel(BaseModel):
    """Unknown fields are errors: a typo in a request should not silently do nothing."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Vec3(WireModel):
    """A point in AI2-THOR's world frame: metres, y up, the floor at y = 0."""

    x: Metres = Field(description="metres")
    y: Metres = Field(0.0, description="metres above the floor")
    z: Metres = Field(description="metres")


class AgentPose(WireModel):
    """The agent's state as ai2thor reports it (position, yaw, camera pitch) plus its hand."""

    position: Vec3 = Field(description="the agent's centre; must lie inside the scene")
    rotation: Degrees = Field(0.0, description="yaw in degrees; 0 faces +z, clockwise")
    horizon: Annotated[float, Strict(), Field(ge=-30.0, le=60.0, allow_inf_nan=False)] = Field(
        0.0, description="camera pitch in degrees, positive looks down"
    )
    held_object: ObjectId | None = Field(None, description="objectId in the agent's hand")


class Goal(WireModel):
    type: str = Field(
        "navigate",
        pattern="^(navigate|pickup)$",
        description="navigate: end within 0.5 m of an instance; pickup: also hold it",
        json_schema_extra={"enum": ["navigate", "pickup"]},
    )
    object_type: ObjectType
    text: str | None = Field(None, max_length=500, description="the instruction, for the VLM")


class BelievedObject(WireModel):
    """An object the planner believes in, or (of a furniture type) a fixture it has seen:
    then `object_id` is the layout's id of that fixture and `position` its centre."""

    object_id: ObjectId
    object_type: BelievedType
    position: Vec3 = Field(description="must lie inside the scene (within 1 m of its floor)")
    confidence: Probability = Field(1.0, description="belief that it is there, 0..1")


class Detection(WireModel):
    object_type: BelievedType
    score: Probability = Field(description="detector confidence, 0..1")
    box: tuple[Finite, Finite, Finite, Finite] | None = Field(
        None, description="x1, y1, x2, y2 in pixels"
    )
    position: Vec3 | None = Field(None, description="world position when depth was given")
    object_id: ObjectId | None = Field(None, description="the instance, when the detector knows")


class HistoryStep(WireModel):
    position: Vec3 = Field(description="where the agent was before the action")
    rotation: Degrees = Field(0.0, description="its yaw then, degrees")
    action: Action | None = Field(None, description="the action it took from there")
