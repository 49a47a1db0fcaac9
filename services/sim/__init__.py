"""The embedded simulator: an AI2-THOR-compatible navigation world that runs anywhere.

`from services.sim import Controller` mirrors `ai2thor.controller.Controller`; importing this
package registers the Gymnasium environment `Foresight/ObjectNav-v0`.
"""

from __future__ import annotations

import gymnasium

from services.sim.controller import Controller

__all__ = ["Controller"]

if "Foresight/ObjectNav-v0" not in gymnasium.registry:
    gymnasium.register(
        id="Foresight/ObjectNav-v0",
        entry_point="services.sim.gym_env:ObjectNavEnv",
        max_episode_steps=None,
    )
