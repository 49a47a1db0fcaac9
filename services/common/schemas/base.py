"""Shared field types and the strict base model."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from services.common.actions import Action
from services.common.categories import object_type


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError("must be a finite number (no NaN or infinity)")
    return v


Finite = Annotated[float, AfterValidator(_finite)]
Metres = Annotated[float, AfterValidator(_finite), Field(ge=-1000.0, le=1000.0)]
Degrees = Annotated[float, AfterValidator(_finite), Field(ge=-3600.0, le=3600.0)]
ObjectType = Annotated[str, AfterValidator(object_type)]
MAX_IMAGE_B64_CHARS = 4 * 1024 * 1024  # ~3 MiB decoded; larger bodies are refused with 413


class WireModel(BaseModel):
    """Unknown fields are errors: a typo in a request should not silently do nothing."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Vec3(WireModel):
    x: Metres
    y: Metres = 0.0
    z: Metres


class AgentPose(WireModel):
    """The agent's state as ai2thor reports it (position, yaw, camera pitch) plus its hand."""

    position: Vec3
    rotation: Degrees = Field(0.0, description="yaw in degrees; 0 faces +z, clockwise")
    horizon: Annotated[float, AfterValidator(_finite), Field(ge=-30.0, le=60.0)] = 0.0
    held_object: str | None = Field(None, max_length=200)


class Goal(WireModel):
    type: str = Field("navigate", pattern="^(navigate|pickup)$")
    object_type: ObjectType
    text: str | None = Field(None, max_length=500)


class BelievedObject(WireModel):
    object_id: str = Field(max_length=200)
    object_type: ObjectType
    position: Vec3
    confidence: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0


class Detection(WireModel):
    object_type: ObjectType
    score: Annotated[float, Field(ge=0.0, le=1.0)]
    box: tuple[float, float, float, float] | None = Field(
        None, description="x1, y1, x2, y2 in pixels"
    )
    position: Vec3 | None = Field(None, description="world position when depth was given")
    object_id: str | None = Field(None, max_length=200)


class HistoryStep(WireModel):
    position: Vec3
    rotation: Degrees = 0.0
    action: Action | None = None


ActionSequence = Annotated[list[Action], Field(min_length=1, max_length=20)]
