"""What the schema cannot check: that a request's places lie in the scene it names.

A memory entry of a furniture type claims a fixture the agent has seen: its id must be one of
the scene's fixtures of that type (422 otherwise), so a client cannot add obstacles the layout
does not have; where it puts that fixture is ignored (the layout's box is used).

The schema bounds every coordinate (±1000 m) but not by the scene: a believed goal or an
agent hundreds of metres outside the room would be simulated in empty space and answered
with nonsense. Positions must lie within SCENE_MARGIN_M of the scene's floor rectangle (a
detector's depth noise can put a wall-mounted object slightly beyond it).
"""

from __future__ import annotations

from collections.abc import Sequence

from services.common.categories import FIXTURE_TYPES
from services.common.schemas.base import Vec3
from services.common.schemas.plan import PlanRequest
from services.planner.errors import PlanError
from services.sim.layouts import ALL_SCENES
from services.sim.scene import SceneLayout
from services.sim.scenes import load_layout

SCENE_MARGIN_M = 1.0


def check_request(request: PlanRequest) -> SceneLayout:
    """The request's scene layout, or PlanError naming the first field that does not fit."""
    name = request.scene.name
    if name not in ALL_SCENES:
        raise PlanError("scene.name", f"unknown scene; valid: {scene_ranges(ALL_SCENES)}")
    layout = load_layout(name)
    _inside(layout, request.state.position, "state.position")
    fixtures = {b.object_id: b.object_type for b in layout.fixtures}
    for i, m in enumerate(request.memory):
        _inside(layout, m.position, f"memory.{i}.position")
        if m.object_type in FIXTURE_TYPES and fixtures.get(m.object_id) != m.object_type:
            raise PlanError(
                f"memory.{i}.object_id",
                f"a {m.object_type} entry must name one of scene {name}'s {m.object_type} "
                "fixtures: send back the `belief` of the previous response unchanged",
            )
    for i, d in enumerate(request.observation.detections or ()):
        if d.position is not None:
            _inside(layout, d.position, f"observation.detections.{i}.position")
    return layout


def scene_ranges(names: Sequence[str]) -> str:
    """'FloorPlan1-4, 10-13, 201-208' for the names FloorPlan1..4, 10..13, 201..208."""
    numbers = sorted(int(n.removeprefix("FloorPlan")) for n in names)
    runs: list[list[int]] = []
    for n in numbers:
        if runs and n == runs[-1][-1] + 1:
            runs[-1].append(n)
        else:
            runs.append([n])
    parts = [f"{r[0]}-{r[-1]}" if len(r) > 1 else f"{r[0]}" for r in runs]
    return "FloorPlan" + ", ".join(parts)


def in_scene(layout: SceneLayout, p: Vec3, margin_m: float = SCENE_MARGIN_M) -> bool:
    xmin, zmin, xmax, zmax = layout.bounds
    return xmin - margin_m <= p.x <= xmax + margin_m and zmin - margin_m <= p.z <= zmax + margin_m


def _inside(layout: SceneLayout, p: Vec3, field: str) -> None:
    if not in_scene(layout, p):
        xmin, zmin, xmax, zmax = layout.bounds
        raise PlanError(
            field,
            f"({p.x:.2f}, {p.z:.2f}) lies outside scene {layout.name}: x must be in "
            f"[{xmin - SCENE_MARGIN_M:.2f}, {xmax + SCENE_MARGIN_M:.2f}] and z in "
            f"[{zmin - SCENE_MARGIN_M:.2f}, {zmax + SCENE_MARGIN_M:.2f}] metres",
        )
