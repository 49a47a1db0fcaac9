"""ai2thor-shaped `event.metadata` for the embedded world (the keys of AgentManager.cs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from services.sim.scene import AGENT_Y_M, CAMERA_HEIGHT_M, Box
from services.sim.world import StepReport, World


def _vec(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def _aabb(cx: float, cy: float, cz: float, sx: float, sy: float, sz: float) -> dict[str, Any]:
    corners = [
        [cx + dx * sx / 2, cy + dy * sy / 2, cz + dz * sz / 2]
        for dx in (1, -1)
        for dy in (1, -1)
        for dz in (1, -1)
    ]
    return {"cornerPoints": corners, "center": _vec(cx, cy, cz), "size": _vec(sx, sy, sz)}


def _static_entry(box: Box, agent: np.ndarray, contents: list[str]) -> dict[str, Any]:
    cx, cy, cz = box.center
    sx, sy, sz = box.size
    return {
        "name": box.object_id.split("|")[0],
        "objectId": box.object_id,
        "objectType": box.object_type,
        "position": _vec(cx, box.ymin, cz),
        "rotation": _vec(0, 0, 0),
        "distance": float(np.hypot(cx - agent[0], cz - agent[1])),
        "visible": False,
        "obstructed": False,
        "pickupable": False,
        "isPickedUp": False,
        "moveable": False,
        "receptacle": box.receptacle,
        "receptacleObjectIds": contents if box.receptacle else None,
        "parentReceptacles": None,
        "axisAlignedBoundingBox": _aabb(cx, cy, cz, sx, sy, sz),
        "objectOrientedBoundingBox": None,
        "mass": 0.0,
        "salientMaterials": None,
    }


def build_metadata(
    world: World,
    *,
    action: str,
    success: bool,
    error: str,
    report: StepReport | None,
    width: int,
    height: int,
    fov: float,
    action_return: Any = None,
) -> dict[str, Any]:
    agent_xz = world.state.xz[0]
    visible = world.visible()
    held = world.held_id
    scene = world.scene
    contents: dict[str, list[str]] = {}
    objects: list[dict[str, Any]] = []
    for i, obj in enumerate(scene.objects):
        x, y, z = world.object_position(obj.object_id)
        sx, sy, sz = obj.size
        on = None if obj.object_id == held else obj.receptacle_id
        if on is not None:
            contents.setdefault(on, []).append(obj.object_id)
        objects.append(
            {
                "name": obj.object_id.split("|")[0],
                "objectId": obj.object_id,
                "objectType": obj.object_type,
                "position": _vec(x, y, z),
                "rotation": _vec(0, 0, 0),
                "distance": float(np.hypot(x - agent_xz[0], z - agent_xz[1])),
                "visible": bool(visible[i]),
                "obstructed": False,
                "pickupable": True,
                "isPickedUp": obj.object_id == held,
                "moveable": True,
                "receptacle": False,
                "receptacleObjectIds": None,
                "parentReceptacles": [on] if on else None,
                "axisAlignedBoundingBox": _aabb(x, y, z, sx, sy, sz),
                "objectOrientedBoundingBox": None,
                "mass": 0.2,
                "salientMaterials": None,
            }
        )
    for box in scene.layout.boxes:
        if box.object_type != "Wall":
            objects.append(_static_entry(box, agent_xz, contents.get(box.object_id, [])))
    blocked = report is not None and report.blocker_id is not None
    bx = scene.layout.bounds
    return {
        "agent": {
            "name": "agent",
            "position": _vec(world.x, AGENT_Y_M, world.z),
            "rotation": _vec(0.0, world.heading, 0.0),
            "cameraHorizon": world.horizon,
            "isStanding": True,
            "inHighFrictionArea": False,
        },
        "objects": objects,
        "inventoryObjects": (
            [{"objectId": held, "objectType": held.split("|")[0]}] if held else []
        ),
        "lastAction": action,
        "lastActionSuccess": bool(success),
        "errorMessage": error,
        "errorCode": "" if success else "ActionFailed",
        "actionReturn": action_return,
        "sceneName": scene.name,
        "sceneBounds": {
            "center": _vec((bx[0] + bx[2]) / 2, scene.layout.ceiling_m / 2, (bx[1] + bx[3]) / 2),
            "size": _vec(bx[2] - bx[0], scene.layout.ceiling_m, bx[3] - bx[1]),
        },
        "fov": fov,
        "screenWidth": width,
        "screenHeight": height,
        "cameraPosition": _vec(world.x, CAMERA_HEIGHT_M, world.z),
        "collided": blocked,
        "collidedObjects": [report.blocker_id] if blocked and report is not None else [],
        "agentId": 0,
        "isSceneAtRest": True,
    }
