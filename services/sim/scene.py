"""Plain data for a scene: its static layout (walls, fixtures, furniture) and its placed objects.

World frame as in AI2-THOR (Unity): x to the right, z forward ("north"), y up; the floor is at
y = 0. A heading of 0 degrees faces +z and headings grow clockwise, so heading 90 faces +x.
Every static thing is an axis-aligned box; its footprint (x, z) is what the agent's circle
collides with, and its height decides what the camera sees over.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Final

import numpy as np
from numpy.typing import NDArray

AGENT_RADIUS_M: Final = 0.2
AGENT_Y_M: Final = 0.9009995  # AI2-THOR's default agent position.y on a floor at y = 0
CAMERA_HEIGHT_M: Final = AGENT_Y_M + 0.675  # ai2thor's default cameraY above the agent origin

# Collision severity classes (paper, section 2)
SEVERITY_HEAVY: Final = 1.0  # walls and heavy fixtures
SEVERITY_FURNITURE: Final = 0.5
SEVERITY_SOFT: Final = 0.2  # small or soft objects
WALL_TYPE: Final = "Wall"  # the floor plan: every other box is a fixture


@dataclass(frozen=True, slots=True)
class Box:
    """A static, axis-aligned box: a wall, a fixture or a piece of furniture."""

    object_id: str
    object_type: str
    xmin: float
    zmin: float
    xmax: float
    zmax: float
    ymin: float
    ymax: float
    severity: float
    receptacle: bool = False
    blocks: bool = True  # False for things the agent passes under or beside (wall shelves)

    @property
    def center(self) -> tuple[float, float, float]:
        return (
            (self.xmin + self.xmax) / 2,
            (self.ymin + self.ymax) / 2,
            (self.zmin + self.zmax) / 2,
        )

    @property
    def size(self) -> tuple[float, float, float]:
        return (self.xmax - self.xmin, self.ymax - self.ymin, self.zmax - self.zmin)


@dataclass(frozen=True, slots=True)
class PlacedObject:
    """A pickupable object resting on a receptacle (or on the floor when receptacle_id is None)."""

    object_id: str
    object_type: str
    x: float
    y: float  # centre height
    z: float
    size: tuple[float, float, float]  # (sx, sy, sz)
    receptacle_id: str | None


@dataclass(frozen=True)
class SceneLayout:
    """The static part of a scene: generated from its name alone."""

    name: str
    room_type: str  # Kitchen, LivingRoom, Bedroom, Bathroom
    bounds: tuple[float, float, float, float]  # xmin, zmin, xmax, zmax of the walls' inner faces
    ceiling_m: float
    boxes: tuple[Box, ...]

    @cached_property
    def blocking(self) -> tuple[Box, ...]:
        return tuple(b for b in self.boxes if b.blocks)

    @cached_property
    def blocking_array(self) -> NDArray[np.float64]:
        """(N, 4) footprints [xmin, zmin, xmax, zmax] of the boxes that block motion."""
        return np.array(
            [[b.xmin, b.zmin, b.xmax, b.zmax] for b in self.blocking], dtype=np.float64
        ).reshape(-1, 4)

    @cached_property
    def blocking_severity(self) -> NDArray[np.float64]:
        return np.array([b.severity for b in self.blocking], dtype=np.float64)

    @cached_property
    def fixtures(self) -> tuple[Box, ...]:
        """Every box but the walls: the furniture an agent learns of only by seeing it."""
        return tuple(b for b in self.boxes if b.object_type != WALL_TYPE)

    @cached_property
    def fixture_ids(self) -> frozenset[str]:
        return frozenset(b.object_id for b in self.fixtures)

    def known(self, fixture_ids: frozenset[str] | set[str]) -> SceneLayout:
        """The layout as an agent that knows the floor plan and these fixtures maps it:
        the walls and the named fixtures, in the layout's order (other ids are ignored)."""
        boxes = tuple(
            b for b in self.boxes if b.object_type == WALL_TYPE or b.object_id in fixture_ids
        )
        return SceneLayout(self.name, self.room_type, self.bounds, self.ceiling_m, boxes)

    @cached_property
    def receptacles(self) -> tuple[Box, ...]:
        return tuple(b for b in self.boxes if b.receptacle)

    def box(self, object_id: str) -> Box:
        for b in self.boxes:
            if b.object_id == object_id:
                return b
        raise KeyError(object_id)


@dataclass(frozen=True)
class Scene:
    """A layout with objects placed by a placement seed."""

    layout: SceneLayout
    placement_seed: int
    objects: tuple[PlacedObject, ...] = field(default=())

    @property
    def name(self) -> str:
        return self.layout.name

    def object(self, object_id: str) -> PlacedObject:
        for o in self.objects:
            if o.object_id == object_id:
                return o
        raise KeyError(object_id)


def object_id(object_type: str, x: float, y: float, z: float) -> str:
    """AI2-THOR's objectId format, e.g. 'Mug|-03.15|+00.82|-03.47'."""
    return f"{object_type}|{x:+06.2f}|{y:+06.2f}|{z:+06.2f}"
