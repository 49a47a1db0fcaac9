"""The `oracle` detector: the embedded simulator's ground truth, seen through a noise model.

An image detector sees across the room, not only within AI2-THOR's 1.5 m interaction range
(`visibilityDistance`): objects count as in view up to DETECTION_RANGE_M when they are inside
the camera's view cone and not occluded.

Noise model (documented in docs/planner.md, applied per visible object and per frame):
- a miss with probability min(0.9, 0.05 + 0.15 * d), d the horizontal distance in metres;
- position noise: Gaussian on x and z with sigma = 0.02 + 0.03 * d metres (y exact);
- a score of 0.95 - 0.1 * d, clipped to [0.5, 0.99];
- a false positive with probability 0.05 per frame: a random category at a random point in
  the view cone, 0.5 to 1.5 m away, with a score drawn from U(0.5, 0.8).
The agent's held object is never reported.

Fixtures (`observe_fixtures`: the furniture of the layout, for the planner's map) are seen by
AI2-THOR's rule for large boxes (`services.sim.fixture_visibility`) up to the same range, and
each visible one is missed with the same probability, d the distance to its footprint; the
draws come from their own stream of the step's seed.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from services.common.categories import OBJECT_TYPES
from services.common.schemas.base import AgentPose, Detection, Vec3
from services.sim.dynamics import BatchState, Statics, visible_mask
from services.sim.fixture_visibility import boxes_visible
from services.sim.physics import circle_box_gap
from services.sim.scene import Scene, SceneLayout

FALSE_POSITIVE_RATE: Final = 0.05
DETECTION_RANGE_M: Final = 6.0
_OBJECT_STREAM: Final = 23
_FIXTURE_STREAM: Final = 29


def miss_probability(distance_m: np.ndarray) -> np.ndarray:
    return np.minimum(0.9, 0.05 + 0.15 * distance_m)


class OracleDetector:
    name = "oracle"
    local = True

    def __init__(self, noise: bool = True) -> None:
        self.noise = noise

    def observe(
        self, scene: Scene, pose: AgentPose, seed: int, fov_deg: float = 90.0
    ) -> list[Detection]:
        statics = Statics.from_scene(scene, visibility_distance=DETECTION_RANGE_M, vfov_deg=fov_deg)
        obj = np.array([[o.x, o.y, o.z] for o in scene.objects]).reshape(1, -1, 3)
        state = BatchState(
            np.array([[pose.position.x, pose.position.z]]),
            np.array([float(pose.rotation) % 360.0]),
            np.array([float(pose.horizon)]),
            np.array([-1], dtype=np.int64),
            obj,
        )
        vis = visible_mask(statics, state)[0]
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), _OBJECT_STREAM]))
        out: list[Detection] = []
        for i, o in enumerate(scene.objects):
            u_miss, nx, nz = rng.random(), rng.normal(), rng.normal()
            if not vis[i] or o.object_id == pose.held_object:
                continue
            d = float(np.hypot(o.x - pose.position.x, o.z - pose.position.z))
            x, z = o.x, o.z
            score = 0.99
            if self.noise:
                if u_miss < float(miss_probability(np.array(d))):
                    continue
                sigma = 0.02 + 0.03 * d
                x, z = x + sigma * nx, z + sigma * nz
                score = float(np.clip(0.95 - 0.1 * d, 0.5, 0.99))
            out.append(
                Detection(
                    object_type=o.object_type,
                    score=score,
                    position=Vec3(x=x, y=o.y, z=z),
                    object_id=o.object_id,
                )
            )
        if self.noise and rng.random() < FALSE_POSITIVE_RATE:
            kind = OBJECT_TYPES[int(rng.integers(len(OBJECT_TYPES)))]
            ang = np.deg2rad(
                pose.rotation + rng.uniform(-statics.hfov_deg / 2, statics.hfov_deg / 2)
            )
            r = rng.uniform(0.5, 1.5)
            out.append(
                Detection(
                    object_type=kind,
                    score=float(rng.uniform(0.5, 0.8)),
                    position=Vec3(
                        x=pose.position.x + r * np.sin(ang),
                        y=0.8,
                        z=pose.position.z + r * np.cos(ang),
                    ),
                    object_id=None,
                )
            )
        return out

    def observe_fixtures(
        self, layout: SceneLayout, pose: AgentPose, seed: int, fov_deg: float = 90.0
    ) -> list[str]:
        """The ids of the layout's fixtures seen from this pose, in layout order."""
        fixtures = layout.fixtures
        if not fixtures:
            return []
        statics = Statics.from_scene(
            Scene(layout, 0), visibility_distance=DETECTION_RANGE_M, vfov_deg=fov_deg
        )
        index = {b.object_id: i for i, b in enumerate(layout.boxes)}
        rows = [index[b.object_id] for b in fixtures]
        agent = np.array([pose.position.x, pose.position.z], dtype=np.float64)
        vis = boxes_visible(
            statics, layout.boxes, agent, float(pose.rotation) % 360.0, float(pose.horizon), rows
        )
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), _FIXTURE_STREAM]))
        u_miss = rng.random(len(fixtures))  # one draw per fixture, seen or not
        if self.noise:
            gap = circle_box_gap(agent[None, :], statics.occluders[rows])[0]
            vis &= u_miss >= miss_probability(gap)
        return [b.object_id for b, v in zip(fixtures, vis, strict=True) if v]
