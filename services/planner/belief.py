"""Perception into belief: detections (given, detected or oracle) merged with the memory.

The memory holds two kinds of entries: the objects the agent believes in (merged below), and
the fixtures it has seen (entries of a furniture type whose `object_id` is the layout's id of
that fixture: `request_checks` refuses any other id). A fixture once seen, or run into (a
failed MoveAhead in the history), stays known for the episode; with the request's `belief`
"perceived" the rollouts block on the walls and those.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from services.common.actions import MOVE_STEP_M
from services.common.categories import FIXTURE_TYPES
from services.common.schemas.base import AgentPose, BelievedObject, Detection, HistoryStep, Vec3
from services.common.schemas.plan import PlanRequest
from services.common.schemas.rollout import Belief
from services.policies.feedback import failed_moves
from services.policies.goal import choose_goal
from services.sim.physics import angle_diff_deg, circle_box_gap
from services.sim.scene import AGENT_RADIUS_M, CAMERA_HEIGHT_M, SceneLayout

MERGE_RADIUS_M = 0.5
NEGATIVE_EVIDENCE = 0.3
FORGET_BELOW = 0.15
VIEW_MARGIN_DEG = 5.0  # only objects well inside the view count as 'should have been seen'
MAX_BELIEVED = 256
# A detection of a furniture type is a sighting of the layout's fixture of that type whose
# footprint is nearest, if it is at most this far from the footprint.
FIXTURE_MATCH_RADIUS_M = 0.5
_FIXTURES = frozenset(FIXTURE_TYPES)


def detections_to_objects(detections: Sequence[Detection]) -> list[BelievedObject]:
    """The detections of movable objects (furniture: `fixture_sightings`) as beliefs."""
    out = []
    for d in detections:
        if d.position is None or d.object_type in _FIXTURES:
            continue  # a 2-D box without depth cannot be placed in the world
        oid = d.object_id or (f"{d.object_type}|det|{d.position.x:+06.2f}|{d.position.z:+06.2f}")
        out.append(
            BelievedObject(
                object_id=oid, object_type=d.object_type, position=d.position, confidence=d.score
            )
        )
    return out


def in_view(
    pose: AgentPose,
    obj: BelievedObject,
    fov_deg: float = 90.0,
    reach_m: float = 1.5,
) -> bool:
    """Whether a remembered object lies well inside the camera's view (occlusion ignored)."""
    dx = obj.position.x - pose.position.x
    dz = obj.position.z - pose.position.z
    dist = math.hypot(dx, dz)
    if dist > reach_m:
        return False
    bearing = math.degrees(math.atan2(dx, dz))
    off = float(angle_diff_deg(np.asarray(bearing), np.asarray(float(pose.rotation))))
    below = math.degrees(math.atan2(CAMERA_HEIGHT_M - obj.position.y, max(dist, 1e-6)))
    half = fov_deg / 2 - VIEW_MARGIN_DEG
    return abs(off) <= half and abs(below - pose.horizon) <= half


def merge(
    memory: Sequence[BelievedObject],
    seen: Sequence[BelievedObject],
    pose: AgentPose | None = None,
    fov_deg: float = 90.0,
) -> list[BelievedObject]:
    """New sightings replace remembered objects of the same type within 0.5 m (or same id).

    Negative evidence: a remembered object that should be in view but was not seen loses 30%
    of its confidence, and is forgotten below 0.15 — so a false positive does not lure the
    agent for the rest of the episode, while a real object survives a few detector misses.
    """
    kept: list[BelievedObject] = []
    for m in memory:
        if (
            pose is not None
            and in_view(pose, m, fov_deg)
            and not any(s.object_type == m.object_type for s in seen)
        ):
            conf = m.confidence * (1.0 - NEGATIVE_EVIDENCE)
            if conf < FORGET_BELOW:
                continue
            m = m.model_copy(update={"confidence": conf})
        replaced = any(
            s.object_id == m.object_id
            or (
                s.object_type == m.object_type
                and (s.position.x - m.position.x) ** 2 + (s.position.z - m.position.z) ** 2
                < MERGE_RADIUS_M**2
            )
            for s in seen
        )
        if not replaced:
            kept.append(m)
    merged = [*seen, *kept]
    return merged[:MAX_BELIEVED]


def fixture_sightings(layout: SceneLayout, detections: Sequence[Detection]) -> set[str]:
    """The fixtures that detections of furniture types saw (FIXTURE_MATCH_RADIUS_M)."""
    seen: set[str] = set()
    for d in detections:
        if d.position is None or d.object_type not in _FIXTURES:
            continue
        same = [b for b in layout.fixtures if b.object_type == d.object_type]
        if not same:
            continue
        fp = np.array([[b.xmin, b.zmin, b.xmax, b.zmax] for b in same], dtype=np.float64)
        gap = circle_box_gap(np.array([[d.position.x, d.position.z]]), fp)[0]
        i = int(np.argmin(gap))
        if gap[i] <= FIXTURE_MATCH_RADIUS_M:
            seen.add(same[i].object_id)
    return seen


def bumped_fixtures(
    layout: SceneLayout, history: Sequence[HistoryStep], state: AgentPose
) -> set[str]:
    """The fixtures the agent ran into: for each MoveAhead of the history that did not move it,
    the fixture nearest the place the move would have put its centre, if that fixture's
    footprint is within the agent's radius of it (a wall or a small object is not a fixture)."""
    moves = failed_moves(history, state)
    fixtures = layout.fixtures
    if not moves or not fixtures:
        return set()
    m = np.array(moves, dtype=np.float64)
    heading = np.deg2rad(m[:, 2])
    ahead = m[:, :2] + MOVE_STEP_M * np.stack([np.sin(heading), np.cos(heading)], axis=1)
    fp = np.array([[b.xmin, b.zmin, b.xmax, b.zmax] for b in fixtures], dtype=np.float64)
    gap = circle_box_gap(ahead, fp)  # (moves, fixtures)
    nearest = np.argmin(gap, axis=1)
    hit = gap[np.arange(len(moves)), nearest] <= AGENT_RADIUS_M
    return {fixtures[int(i)].object_id for i, h in zip(nearest, hit, strict=True) if h}


def split_memory(memory: Sequence[BelievedObject]) -> tuple[list[BelievedObject], set[str]]:
    """The remembered objects, and the ids of the remembered fixtures (checked already)."""
    objects = [m for m in memory if m.object_type not in _FIXTURES]
    return objects, {m.object_id for m in memory if m.object_type in _FIXTURES}


def fixture_entries(layout: SceneLayout, known: set[str] | frozenset[str]) -> list[BelievedObject]:
    """The known fixtures as belief entries (layout order): the client sends them back."""
    return [
        BelievedObject(
            object_id=b.object_id,
            object_type=b.object_type,
            position=Vec3(x=b.center[0], y=b.center[1], z=b.center[2]),
        )
        for b in layout.fixtures
        if b.object_id in known
    ]


def build_belief(
    request: PlanRequest, objects: list[BelievedObject], fixtures: set[str] | None = None
) -> Belief:
    """The wire belief; `fixtures` the known ones, used when the request's belief is
    'perceived' (with 'full' the rollouts use the whole layout)."""
    best = choose_goal(objects, request.goal.object_type, request.state)
    goal_id = best.object_id if best is not None else None
    known = None if request.belief == "full" else sorted(fixtures or ())
    return Belief(
        scene=request.scene,
        agent=request.state,
        objects=objects,
        goal=request.goal,
        goal_object_id=goal_id,
        known_fixtures=known,
    )
