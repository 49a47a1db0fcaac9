"""`services.sim.Controller`: ai2thor's Controller calling shape over the embedded simulator.

    c = Controller(scene="FloorPlan201", width=300, height=300, renderDepthImage=True)
    event = c.step(action="MoveAhead")
    event.metadata["lastActionSuccess"], event.frame, event.depth_frame

As in ai2thor, a failed action never raises (lastActionSuccess=False and an errorMessage);
bad arguments (an unknown action, a missing or unknown objectId, a wrong type) raise ValueError.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from services.common.actions import Action
from services.sim.dynamics import Outcome, Statics
from services.sim.event import Event, RenderFn
from services.sim.metadata import build_metadata
from services.sim.physics import first_blocker
from services.sim.scene import Scene
from services.sim.world import ActuationNoise, StepReport, World

_INIT_KEYS = {
    "scene",
    "width",
    "height",
    "fieldOfView",
    "gridSize",
    "renderImage",
    "renderDepthImage",
    "renderInstanceSegmentation",
    "visibilityDistance",
    "rotateStepDegrees",
    "snapToGrid",
    "agentMode",
    "headless",
    "quality",
    "placementSeed",
    "seed",
    "actuationNoise",
    "agentPose",
}
_STEP_ACTIONS = {a.value: a for a in Action}
_OTHER_ACTIONS = {
    "Pass",
    "Done",
    "Teleport",
    "TeleportFull",
    "GetReachablePositions",
    "InitialRandomSpawn",
    "SetObjectPoses",
}


def _load_scene(name: str, placement_seed: int) -> Scene:
    from services.sim.scenes import load_scene

    return load_scene(name, placement_seed)


class Controller:
    def __init__(self, scene: str | Scene = "FloorPlan1", **params: Any) -> None:
        unknown = sorted(set(params) - _INIT_KEYS)
        if unknown:
            raise ValueError(
                f"unknown initialization parameter(s) {unknown}; valid: {sorted(_INIT_KEYS)}"
            )
        self.initialization_parameters: dict[str, Any] = {
            "width": 300,
            "height": 300,
            "fieldOfView": 90.0,
            "gridSize": 0.25,
            "renderImage": True,
            "renderDepthImage": False,
            "renderInstanceSegmentation": False,
            "visibilityDistance": 1.5,
            "rotateStepDegrees": 15.0,
            "placementSeed": 0,
            "seed": 0,
            "actuationNoise": False,
            "agentPose": None,
        }
        self.initialization_parameters.update(params)
        self._validate_init()
        self._renderer: Any = None
        self.scene: Scene
        self.last_event: Event
        # The kernel's report of the last navigation/interaction step (severity, grasp, drop),
        # for callers that need more than the metadata (the ai2thor bridge).
        self.last_report: StepReport | None = None
        self.reset(scene)

    # --- lifecycle -----------------------------------------------------------------------
    def _validate_init(self) -> None:
        p = self.initialization_parameters
        for key in ("width", "height"):
            if not isinstance(p[key], int) or not 16 <= p[key] <= 2048:
                raise ValueError(f"{key} must be an integer in [16, 2048], got {p[key]!r}")
        if not 1.0 < float(p["fieldOfView"]) < 179.0:
            raise ValueError(f"fieldOfView must be in (1, 179) degrees, got {p['fieldOfView']!r}")
        if float(p["rotateStepDegrees"]) != 15.0:
            raise ValueError("the embedded simulator rotates in 15-degree steps (paper, sec. 2)")
        if float(p["gridSize"]) != 0.25:
            raise ValueError("the embedded simulator moves in 0.25 m steps (paper, sec. 2)")
        if float(p["visibilityDistance"]) <= 0:
            raise ValueError("visibilityDistance must be positive")

    def reset(self, scene: str | Scene | None = None, **params: Any) -> Event:
        if params:
            self.initialization_parameters.update(params)
            self._validate_init()
        p = self.initialization_parameters
        if scene is None:
            scene = self.scene.name
        if isinstance(scene, Scene):
            self.scene = scene
        else:
            if not isinstance(scene, str):
                raise ValueError(f"scene must be a scene name, got {scene!r}")
            self.scene = _load_scene(scene, int(p["placementSeed"]))
        self._renderer = None
        self._build_world(self._start_pose())
        self.last_event = self._event("Initialize", None, True, "")
        return self.last_event

    def stop(self) -> None:
        """Nothing to shut down in-process; kept for ai2thor compatibility."""
        self._renderer = None

    def __enter__(self) -> Controller:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _start_pose(self) -> tuple[float, float, float, float]:
        pose = self.initialization_parameters.get("agentPose")
        if pose:
            return (
                float(pose["x"]),
                float(pose["z"]),
                float(pose.get("rotation", 0.0)),
                float(pose.get("horizon", 0.0)),
            )
        reach = self.reachable_positions(seed_xz=None)
        bx = self.scene.layout.bounds
        centre = np.array([(bx[0] + bx[2]) / 2, (bx[1] + bx[3]) / 2])
        best = reach[int(np.argmin(np.sum((reach - centre) ** 2, axis=1)))]
        return float(best[0]), float(best[1]), 0.0, 0.0

    def _build_world(self, pose: tuple[float, float, float, float]) -> None:
        p = self.initialization_parameters
        noise = p["actuationNoise"]
        if noise is True:
            noise = ActuationNoise()
        elif noise is False or noise is None:
            noise = None
        self.world = World(
            self.scene,
            x=pose[0],
            z=pose[1],
            heading=pose[2],
            horizon=pose[3],
            seed=int(p["seed"]),
            noise=noise,
            visibility_distance=float(p["visibilityDistance"]),
            vfov_deg=float(p["fieldOfView"]),
            aspect=p["width"] / p["height"],
        )

    # --- stepping ------------------------------------------------------------------------
    def step(self, action: str | dict[str, Any] | None = None, **kwargs: Any) -> Event:
        if isinstance(action, dict):
            kwargs = {**action, **kwargs}
            action = kwargs.pop("action", None)
        if not isinstance(action, str):
            raise ValueError(f"action must be a string naming an action, got {action!r}")
        kwargs.pop("renderImage", None)
        if action in _STEP_ACTIONS:
            self.last_event = self._step_action(_STEP_ACTIONS[action], kwargs)
        elif action in _OTHER_ACTIONS:
            self.last_event = getattr(self, f"_do_{action}")(**kwargs)
        else:
            valid = sorted([*_STEP_ACTIONS, *_OTHER_ACTIONS])
            raise ValueError(f"Invalid action: {action!r}; valid actions: {valid}")
        return self.last_event

    def _step_action(self, action: Action, kwargs: dict[str, Any]) -> Event:
        allowed = {"objectId", "forceAction", "placeStationary"}
        needs_id = action in (Action.PICKUP, Action.PUT)
        extra = set(kwargs) - (allowed if needs_id else set())
        if extra:
            raise ValueError(f"{action.value} got unexpected argument(s): {sorted(extra)}")
        object_id = kwargs.get("objectId")
        if needs_id:
            if not isinstance(object_id, str):
                raise ValueError(f"{action.value} requires objectId (a string)")
            known = set(self.world.object_ids) | {b.object_id for b in self.scene.layout.boxes}
            if object_id not in known:
                raise ValueError(f"objectId {object_id!r} does not exist in {self.scene.name}")
            if action is Action.PICKUP and object_id not in self.world.object_ids:
                # Time still passes (and a held object may slip), as in the batch path's
                # target-less PickupObject, so both paths draw the same random stream.
                object_id = None
            receptacles = {b.object_id for b in self.scene.layout.receptacles}
            if action is Action.PUT and object_id not in receptacles:
                return self._event(action.value, None, False, f"{object_id} is not a receptacle")
        report = self.world.apply(action, object_id)
        self.last_report = report
        name = object_id if object_id is not None else kwargs.get("objectId")
        return self._event(action.value, report, report.success, _message(report, name))

    # --- non-kernel actions --------------------------------------------------------------
    def _do_Pass(self) -> Event:
        return self._event("Pass", None, True, "")

    def _do_Done(self) -> Event:
        return self._event("Done", None, True, "")

    def _do_Teleport(self, **kw: Any) -> Event:
        return self._teleport("Teleport", kw)

    def _do_TeleportFull(self, **kw: Any) -> Event:
        return self._teleport("TeleportFull", kw)

    def _teleport(self, name: str, kw: dict[str, Any]) -> Event:
        allowed = {"position", "rotation", "horizon", "standing", "x", "y", "z", "forceAction"}
        extra = set(kw) - allowed
        if extra:
            raise ValueError(f"{name} got unexpected argument(s): {sorted(extra)}")
        w = self.world
        pos = kw.get("position") or {}
        if not isinstance(pos, dict):
            raise ValueError("position must be a dict with x, y, z")
        try:
            x = float(pos.get("x", kw.get("x", w.x)))
            z = float(pos.get("z", kw.get("z", w.z)))
            rot = kw.get("rotation", w.heading)
            heading = float(rot["y"] if isinstance(rot, dict) else rot)
            horizon = float(kw.get("horizon", w.horizon))
        except (TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"{name}: bad pose argument ({exc})") from None
        if w.teleport(x, z, heading, horizon):
            return self._event(name, None, True, "")
        return self._event(
            name, None, False, f"{name} failed: ({x:.3f}, {z:.3f}) is not a free position"
        )

    def _do_GetReachablePositions(self, **kw: Any) -> Event:
        reach = self.reachable_positions(seed_xz=(self.world.x, self.world.z))
        from services.sim.scene import AGENT_Y_M

        ret = [{"x": float(x), "y": AGENT_Y_M, "z": float(z)} for x, z in reach]
        return self._event("GetReachablePositions", None, True, "", action_return=ret)

    def _do_InitialRandomSpawn(self, randomSeed: int = 0, **kw: Any) -> Event:
        if not isinstance(randomSeed, int):
            raise ValueError("randomSeed must be an integer")
        pose = (self.world.x, self.world.z, self.world.heading, self.world.horizon)
        self.initialization_parameters["placementSeed"] = randomSeed
        self.scene = _load_scene(self.scene.name, randomSeed)
        self._renderer = None
        self._build_world(pose)
        return self._event("InitialRandomSpawn", None, True, "")

    def _do_SetObjectPoses(self, objectPoses: list[dict[str, Any]] | None = None) -> Event:
        if not isinstance(objectPoses, list):
            raise ValueError("SetObjectPoses requires objectPoses, a list of dicts")
        for pose in objectPoses:
            oid = pose.get("objectId") or pose.get("objectName")
            p = pose.get("position")
            if not isinstance(oid, str) or not isinstance(p, dict):
                raise ValueError("each object pose needs objectName/objectId and position")
            self.world.set_object_position(oid, float(p["x"]), float(p["y"]), float(p["z"]))
        return self._event("SetObjectPoses", None, True, "")

    # --- helpers -------------------------------------------------------------------------
    def reachable_positions(self, seed_xz: tuple[float, float] | None) -> np.ndarray:
        """Lattice points (gridSize apart) the agent fits at, connected to seed_xz (or all)."""
        g = float(self.initialization_parameters["gridSize"])
        bx = self.scene.layout.bounds
        if seed_xz is None:
            ox, oz = bx[0], bx[1]
        else:
            ox, oz = seed_xz
        xs = ox + g * np.arange(int(np.floor((bx[0] - ox) / g)), int(np.ceil((bx[2] - ox) / g)) + 1)
        zs = oz + g * np.arange(int(np.floor((bx[1] - oz) / g)), int(np.ceil((bx[3] - oz) / g)) + 1)
        gx, gz = np.meshgrid(xs, zs, indexing="ij")
        pts = np.stack([gx.ravel(), gz.ravel()], axis=1)
        # reset() asks for reachable positions before the new scene's world exists
        world = getattr(self, "world", None)
        statics = (
            world.statics
            if world is not None and world.scene is self.scene
            else (Statics.from_scene(self.scene))
        )
        free = first_blocker(pts, statics.boxes, statics.radius) < 0
        free &= (
            (pts[:, 0] > bx[0]) & (pts[:, 0] < bx[2]) & (pts[:, 1] > bx[1]) & (pts[:, 1] < bx[3])
        )
        grid = free.reshape(gx.shape)
        if seed_xz is None:
            return np.asarray(pts[free])
        start = (round((seed_xz[0] - xs[0]) / g), round((seed_xz[1] - zs[0]) / g))
        seen = np.zeros_like(grid)
        if not (0 <= start[0] < grid.shape[0] and 0 <= start[1] < grid.shape[1]) or not grid[start]:
            return np.asarray(pts[free])
        queue = deque([start])
        seen[start] = True
        while queue:
            i, j = queue.popleft()
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = i + di, j + dj
                if (
                    0 <= a < grid.shape[0]
                    and 0 <= b < grid.shape[1]
                    and grid[a, b]
                    and not seen[a, b]
                ):
                    seen[a, b] = True
                    queue.append((a, b))
        return np.stack([gx[seen], gz[seen]], axis=1)

    def _render_fn(self) -> RenderFn | None:
        p = self.initialization_parameters
        if not p["renderImage"]:
            return None
        from services.sim.frames import render_event_images

        if self._renderer is None:
            from services.sim.frames import make_renderer

            self._renderer = make_renderer(self.scene, p["width"], p["height"], p["fieldOfView"])
        renderer = self._renderer
        world = self.world
        state = world.state.copy()
        depth = bool(p["renderDepthImage"])
        instances = bool(p["renderInstanceSegmentation"])
        return lambda: render_event_images(renderer, world, state, depth, instances)

    def _event(
        self,
        action: str,
        report: StepReport | None,
        success: bool,
        error: str,
        action_return: Any = None,
    ) -> Event:
        p = self.initialization_parameters
        md = build_metadata(
            self.world,
            action=action,
            success=success,
            error=error,
            report=report,
            width=p["width"],
            height=p["height"],
            fov=float(p["fieldOfView"]),
            action_return=action_return,
        )
        return Event(md, self._render_fn())


def _message(report: StepReport, object_id: str | None) -> str:
    o = report.outcome
    if o is Outcome.OK:
        return ""
    if o is Outcome.BLOCKED:
        return f"{report.blocker_type} is blocking Agent 0 from moving by (0.0000, 0.0000, 0.2500)."
    if o is Outcome.HORIZON_LIMIT:
        return "can't look beyond the camera horizon limits [-30, 60] degrees"
    if o is Outcome.HANDS_FULL:
        return "Agent hand already has an object"
    if o is Outcome.NOT_VISIBLE:
        return f"{object_id} is not interactable and (perhaps it is occluded by something)."
    if o is Outcome.GRASP_FAILED:
        return f"grasp of {object_id} failed (P = sigmoid(5 * (0.3 - d)))"
    if o is Outcome.NOT_PICKUPABLE:
        return f"{object_id} is not pickupable"
    if o is Outcome.NOTHING_HELD:
        return "Nothing is in the agent's hand to put"
    if o is Outcome.RECEPTACLE_OUT_OF_REACH:
        return f"{object_id} is beyond the agent's reach"
    return o.name.lower().replace("_", " ")
