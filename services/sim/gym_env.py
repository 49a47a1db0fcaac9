"""`Foresight/ObjectNav-v0`: the embedded simulator as a Gymnasium environment.

Observation: {"state": the 12-number S_t (services/sim/state.py), "goal": the target category
index (Discrete(15)), "goal_vector": the target's offset from the agent in metres (x, z), and
with obs_mode="rgb" an "rgb" 300x300 frame}. Actions: Discrete(7) over the action set;
PickupObject aims at the nearest target instance, PutObject at the nearest receptacle.
Reward: geodesic metres gained, -0.1 x collision severity, -0.01 per step, +1 on success.
The episode terminates within 0.5 m of the target and truncates after max_steps.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from services.common.actions import ACTIONS, Action
from services.common.categories import OBJECT_TYPES
from services.sim.controller import Controller
from services.sim.layouts import ALL_SCENES
from services.sim.paths import SUCCESS_RADIUS_M, DistanceField, geodesic_field
from services.sim.state import STATE_DIM, state_vector

BOUND = 100.0  # metres; every scene fits well inside


class ObjectNavEnv(gym.Env[dict[str, Any], np.int64]):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012 (gymnasium API)

    def __init__(
        self,
        scene: str = "FloorPlan201",
        placement_seed: int = 0,
        target_type: str | None = None,
        max_steps: int = 100,
        obs_mode: str = "state",
        render_mode: str | None = None,
        actuation_noise: bool = False,
    ) -> None:
        if scene not in ALL_SCENES:
            raise ValueError(f"unknown scene {scene!r}")
        if obs_mode not in ("state", "rgb"):
            raise ValueError("obs_mode must be 'state' or 'rgb'")
        self.scene_name = scene
        self.placement_seed = placement_seed
        self.fixed_target = target_type
        self.max_steps = max_steps
        self.obs_mode = obs_mode
        self.render_mode = render_mode
        self.actuation_noise = actuation_noise
        self.action_space = spaces.Discrete(len(ACTIONS))
        obs: dict[str, spaces.Space[Any]] = {
            "state": spaces.Box(-BOUND, BOUND, (STATE_DIM,), np.float32),
            "goal": spaces.Discrete(len(OBJECT_TYPES)),
            "goal_vector": spaces.Box(-BOUND, BOUND, (2,), np.float32),
        }
        if obs_mode == "rgb":
            obs["rgb"] = spaces.Box(0, 255, (300, 300, 3), np.uint8)
        self.observation_space = spaces.Dict(obs)
        self._controller: Controller | None = None
        self._field: DistanceField | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        render = self.obs_mode == "rgb" or self.render_mode == "rgb_array"
        c = Controller(
            scene=self.scene_name,
            placementSeed=self.placement_seed,
            renderImage=render,
            actuationNoise=self.actuation_noise,
            seed=int(rng.integers(2**31)),
        )
        types = sorted({o.object_type for o in c.scene.objects})
        target = (
            options.get("target_type") or self.fixed_target or types[int(rng.integers(len(types)))]
        )
        if target not in types:
            raise ValueError(f"{target!r} is not placed in {self.scene_name}")
        self.target = target
        self._targets = np.array(
            [[o.x, o.z] for o in c.scene.objects if o.object_type == target], dtype=np.float64
        )
        reach = c.reachable_positions(seed_xz=(c.world.x, c.world.z))
        far = reach[
            np.min(
                np.hypot(
                    reach[:, None, 0] - self._targets[None, :, 0],
                    reach[:, None, 1] - self._targets[None, :, 1],
                ),
                axis=1,
            )
            > 1.0
        ]
        pool = far if len(far) else reach
        start = options.get("start")
        if start is None:
            p = pool[int(rng.integers(len(pool)))]
            start = {
                "x": float(p[0]),
                "z": float(p[1]),
                "rotation": float(rng.integers(24) * 15.0),
                "horizon": 0.0,
            }
        if not c.world.teleport(
            start["x"], start["z"], start.get("rotation", 0.0), start.get("horizon", 0.0)
        ):
            raise ValueError(f"start {start} is not a free pose")
        self._controller = c
        self._fields = [geodesic_field(c.scene.layout, t) for t in self._targets]
        self._steps = 0
        self._last_dist = self._distance()
        return self._obs(), {"target": target, "geodesic_m": self._last_dist}

    def _distance(self) -> float:
        assert self._controller is not None
        p = np.array([[self._controller.world.x, self._controller.world.z]])
        return float(min(float(f.at(p)[0]) for f in self._fields))

    def _success(self) -> bool:
        assert self._controller is not None
        w = self._controller.world
        return bool(
            np.min(np.hypot(self._targets[:, 0] - w.x, self._targets[:, 1] - w.z))
            <= SUCCESS_RADIUS_M
        )

    def _obs(self) -> dict[str, Any]:
        assert self._controller is not None
        w = self._controller.world
        d = self._targets - np.array([w.x, w.z])
        nearest = d[int(np.argmin(np.hypot(d[:, 0], d[:, 1])))]
        obs: dict[str, Any] = {
            "state": state_vector(w),
            "goal": OBJECT_TYPES.index(self.target),
            "goal_vector": nearest.astype(np.float32),
        }
        if self.obs_mode == "rgb":
            frame = self._controller.last_event.frame
            assert frame is not None
            obs["rgb"] = frame
        return obs

    def step(self, action: np.int64) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        assert self._controller is not None, "call reset() first"
        a = ACTIONS[int(action)]
        c = self._controller
        kwargs: dict[str, Any] = {}
        w = c.world
        if a is Action.PICKUP:
            objs = [o for o in c.scene.objects if o.object_type == self.target]
            kwargs["objectId"] = min(
                objs, key=lambda o: (o.x - w.x) ** 2 + (o.z - w.z) ** 2
            ).object_id
        elif a is Action.PUT:
            recs = c.scene.layout.receptacles
            if recs:
                kwargs["objectId"] = min(
                    recs, key=lambda b: (b.center[0] - w.x) ** 2 + (b.center[2] - w.z) ** 2
                ).object_id
        event = c.step(action=a.value, **kwargs)
        self._steps += 1
        dist = self._distance()
        report = c.world.collisions[-1] if event.metadata["collided"] else None
        reward = (
            (self._last_dist - dist) if np.isfinite(dist) and np.isfinite(self._last_dist) else 0.0
        )
        reward -= 0.01 + (0.1 * report.severity if report is not None else 0.0)
        self._last_dist = dist
        terminated = self._success()
        if terminated:
            reward += 1.0
        truncated = self._steps >= self.max_steps and not terminated
        info = {
            "lastActionSuccess": event.metadata["lastActionSuccess"],
            "errorMessage": event.metadata["errorMessage"],
            "collided": event.metadata["collided"],
            "geodesic_m": dist,
        }
        return self._obs(), float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array" or self._controller is None:
            return None
        return self._controller.last_event.frame
