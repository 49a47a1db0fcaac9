"""Simulate candidates from a wire Belief: what every rollout executor and worker runs.

The belief is the agent's state, the objects it believes in and the static map it knows: the
scene's layout regenerated from the scene name, either whole (`known_fixtures` None) or as the
floor plan (the walls) plus the fixtures it names. Geodesic distance fields to the believed goal
are cached per (scene, known fixtures, goal position), since consecutive steps of an episode
share them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from functools import lru_cache
from typing import Final

import numpy as np

from services.common.actions import ACTION_INDEX
from services.common.schemas.rollout import (
    EXPLORATION_CELL_M,
    Belief,
    CandidateSpec,
    CollisionEvent,
    DropEvent,
    GraspEvent,
    Trajectory,
)
from services.sim.cost_to_go import actions_to_goal
from services.sim.dynamics import BatchState, Statics
from services.sim.paths import DistanceField, free_space_grid, geodesic_field
from services.sim.rollout import RolloutBatch, candidate_uniforms, rollout_batch
from services.sim.scene import PlacedObject, Scene, SceneLayout
from services.sim.scenes import load_layout

BELIEVED_OBJECT_SIZE: Final = (0.12, 0.12, 0.12)
_FieldKey = tuple[str, tuple[str, ...] | None, float, float]


def prewarm(names: Sequence[str] | None = None) -> None:
    """Build the layouts, free-space grids and their graphs of these scenes (default: the
    paper's 30) now, so that no plan pays for them: ~0.6 s for all 30, per process."""
    from services.sim.layouts import ALL_SCENES

    for name in names if names is not None else ALL_SCENES:
        grid = free_space_grid(load_layout(name))
        _ = grid._graph, grid._node_index


def known_layout(belief: Belief) -> SceneLayout:
    """The map the belief simulates in: the whole layout, or the walls and known fixtures."""
    key = _map_key(belief)
    return load_layout(belief.scene.name) if key is None else _known(belief.scene.name, key)


@lru_cache(maxsize=256)
def _known(name: str, fixture_ids: tuple[str, ...]) -> SceneLayout:
    return load_layout(name).known(frozenset(fixture_ids))


def _map_key(belief: Belief) -> tuple[str, ...] | None:
    return None if belief.known_fixtures is None else tuple(sorted(set(belief.known_fixtures)))


def cells_of(xz: np.ndarray) -> list[tuple[int, int]]:
    """Distinct exploration cells of a path, in order of first visit."""
    cells = np.floor(np.asarray(xz) / EXPLORATION_CELL_M).astype(np.int64)
    seen: dict[tuple[int, int], None] = {}
    for c in cells:
        seen.setdefault((int(c[0]), int(c[1])), None)
    return list(seen)


class RolloutSimulator:
    def __init__(self, max_fields: int = 256) -> None:
        self._fields: OrderedDict[_FieldKey, DistanceField] = OrderedDict()
        self._max_fields = max_fields
        self.field_hits = 0
        self.field_misses = 0

    def field(
        self,
        layout: SceneLayout,
        goal_xz: tuple[float, float],
        known: tuple[str, ...] | None = None,
    ) -> DistanceField:
        """The distance field to the goal rounded to 1 cm on `layout` (cached per process).

        `layout` must be the one `known` names (`known_layout`): None the whole layout, else
        the walls and those fixtures; the key holds the sorted ids themselves, so two maps
        never share a field. Computing it for the rounded goal, not the first goal that
        rounds to the same key, makes every answer a function of the request alone: with the
        exact goal, a process's answer depended on which nearby goal it had met first
        (results differed between runs that spread episodes over processes differently).
        """
        key = (layout.name, known, round(goal_xz[0], 2), round(goal_xz[1], 2))
        f = self._fields.get(key)
        if f is None:
            self.field_misses += 1
            f = geodesic_field(layout, np.array(key[2:], dtype=np.float64))
            self._fields[key] = f
            if len(self._fields) > self._max_fields:
                self._fields.popitem(last=False)
        else:
            self.field_hits += 1
            self._fields.move_to_end(key)
        return f

    def actions_to_goal(
        self, belief: Belief, poses: np.ndarray, lengths: np.ndarray
    ) -> np.ndarray | None:
        """(K, 2) estimated actions to the goal at the start and after the last action."""
        goal = _goal_position(belief)
        if goal is None:
            return None
        layout = known_layout(belief)
        field = self.field(layout, (goal[0], goal[2]), _map_key(belief))
        k = np.arange(poses.shape[0])
        ends = np.stack([poses[:, 0, :], poses[k, lengths, :]], axis=1)
        cost = actions_to_goal(
            field, ends[..., :2].reshape(-1, 2), ends[..., 2].reshape(-1), layout.blocking_array
        )
        return cost.reshape(-1, 2)

    def goal_distances(self, belief: Belief, xz: np.ndarray) -> np.ndarray | None:
        """Geodesic metres from each point to the believed goal (euclidean where off-grid)."""
        goal = _goal_position(belief)
        if goal is None:
            return None
        field = self.field(known_layout(belief), (goal[0], goal[2]), _map_key(belief))
        d = field.at(xz)
        euclid = np.hypot(xz[..., 0] - goal[0], xz[..., 1] - goal[2])
        return np.where(np.isfinite(d), d, euclid)

    def simulate(
        self, belief: Belief, candidates: Sequence[CandidateSpec], seed: int
    ) -> list[Trajectory]:
        layout = known_layout(belief)
        scene, goal_idx, held_idx = _scene_from_belief(layout, belief)
        statics = Statics.from_scene(scene)
        h = max(len(c.actions) for c in candidates)
        k = len(candidates)
        acts = np.zeros((k, h), dtype=np.int64)
        lengths = np.array([len(c.actions) for c in candidates])
        for i, c in enumerate(candidates):
            acts[i, : len(c.actions)] = [ACTION_INDEX[a] for a in c.actions]
        start = _start_state(scene, belief, held_idx)
        uniforms = candidate_uniforms(seed, [c.index for c in candidates], h)
        batch = rollout_batch(
            statics, start, acts, uniforms, targets=np.full(k, goal_idx, dtype=np.int64)
        )
        dist = self.goal_distances(belief, batch.poses[:, :, :2])
        cost = self.actions_to_goal(belief, batch.poses, lengths)
        return [
            _trajectory(batch, i, int(lengths[i]), c.index, layout, scene, goal_idx, dist, cost)
            for i, c in enumerate(candidates)
        ]


def _goal_position(belief: Belief) -> tuple[float, float, float] | None:
    if belief.goal_object_id is None:
        return None
    for o in belief.objects:
        if o.object_id == belief.goal_object_id:
            return (o.position.x, o.position.y, o.position.z)
    return None


def _scene_from_belief(layout: SceneLayout, belief: Belief) -> tuple[Scene, int, int]:
    objects = [
        PlacedObject(
            o.object_id,
            o.object_type,
            o.position.x,
            o.position.y,
            o.position.z,
            BELIEVED_OBJECT_SIZE,
            None,
        )
        for o in belief.objects
    ]
    ids = [o.object_id for o in objects]
    held = belief.agent.held_object
    if held is not None and held not in ids:
        p = belief.agent.position
        objects.append(
            PlacedObject(held, held.split("|")[0], p.x, 1.2, p.z, BELIEVED_OBJECT_SIZE, None)
        )
        ids.append(held)
    goal_idx = ids.index(belief.goal_object_id) if belief.goal_object_id in ids else -1
    held_idx = ids.index(held) if held is not None else -1
    return Scene(layout, belief.scene.placement_seed, tuple(objects)), goal_idx, held_idx


def _start_state(scene: Scene, belief: Belief, held_idx: int) -> BatchState:
    a = belief.agent
    obj = np.array([[o.x, o.y, o.z] for o in scene.objects], dtype=np.float64).reshape(1, -1, 3)
    return BatchState(
        np.array([[a.position.x, a.position.z]]),
        np.array([float(a.rotation) % 360.0]),
        np.array([float(a.horizon)]),
        np.array([held_idx], dtype=np.int64),
        obj,
    )


def _trajectory(
    batch: RolloutBatch,
    i: int,
    n: int,
    index: int,
    layout: SceneLayout,
    scene: Scene,
    goal_idx: int,
    dist: np.ndarray | None,
    cost: np.ndarray | None,
) -> Trajectory:
    blocking = layout.blocking
    ids = [o.object_id for o in scene.objects]
    poses = batch.poses[i, : n + 1]
    collisions = [
        CollisionEvent(
            step=t,
            object_id=blocking[int(batch.blocker[i, t])].object_id,
            object_type=blocking[int(batch.blocker[i, t])].object_type,
            severity=float(batch.severity[i, t]),
        )
        for t in range(n)
        if batch.blocker[i, t] >= 0
    ]
    grasps = [
        GraspEvent(step=t, object_id=ids[goal_idx], success=bool(batch.grasped[i, t]))
        for t in range(n)
        if goal_idx >= 0 and (batch.grasped[i, t] or batch.grasp_failed[i, t])
    ]
    drops = [
        DropEvent(step=t, object_id=ids[int(batch.dropped[i, t])])
        for t in range(n)
        if batch.dropped[i, t] >= 0
    ]
    return Trajectory(
        index=index,
        poses=[(float(p[0]), float(p[1]), float(p[2]), float(p[3])) for p in poses],
        action_success=[bool(s) for s in batch.success[i, :n]],
        collisions=collisions,
        goal_distance_m=None if dist is None else [float(d) for d in dist[i, : n + 1]],
        actions_to_goal=None if cost is None else (float(cost[i, 0]), float(cost[i, 1])),
        grasps=grasps,
        drops=drops,
        holding_goal=goal_idx >= 0 and int(batch.held[i, n]) == goal_idx,
        cells_visited=cells_of(poses[:, :2]),
    )
