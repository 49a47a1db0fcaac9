"""The paper's 12-number agent state S_t (section 2: pose, orientation, gripper, holdings).

index  meaning
0-2    agent position x, y, z in metres (world frame, y up)
3, 4   sin and cos of the yaw (0 faces +z, clockwise)
5      camera horizon / 90 degrees (positive looks down)
6      gripper closed: 1.0 while something is held, else 0.0
7      holding flag: 1.0 if the held object is a goal-category object, else 0.0
8      held object's category index + 1, divided by 16 (0.0 when nothing is held)
9-11   held object's position relative to the agent, metres (0.0 when nothing is held)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from services.common.categories import OBJECT_TYPES
from services.sim.scene import AGENT_Y_M
from services.sim.world import World

STATE_DIM = 12


def state_vector(world: World) -> NDArray[np.float32]:
    v = np.zeros(STATE_DIM, dtype=np.float32)
    v[0], v[1], v[2] = world.x, AGENT_Y_M, world.z
    yaw = math.radians(world.heading)
    v[3], v[4] = math.sin(yaw), math.cos(yaw)
    v[5] = world.horizon / 90.0
    held = world.held_id
    if held is not None:
        kind = held.split("|")[0]
        v[6] = 1.0
        v[7] = 1.0 if kind in OBJECT_TYPES else 0.0
        v[8] = (OBJECT_TYPES.index(kind) + 1) / 16.0 if kind in OBJECT_TYPES else 0.0
        x, y, z = world.object_position(held)
        v[9], v[10], v[11] = x - world.x, y - AGENT_Y_M, z - world.z
    return v
