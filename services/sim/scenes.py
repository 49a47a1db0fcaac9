"""Loading the paper's scenes by name: layout from the name, objects from a placement seed.

Both steps are pure, so their results are cached: a layout is built once per process and a
placement once per (name, seed), and every caller gets the same immutable objects.
"""

from __future__ import annotations

from functools import lru_cache

from services.sim.layouts import generate_layout
from services.sim.placement import place_objects
from services.sim.scene import Scene, SceneLayout


@lru_cache(maxsize=64)
def load_layout(name: str) -> SceneLayout:
    """The static layout of a paper scene; ValueError for an unknown name."""
    return generate_layout(name)


@lru_cache(maxsize=256)
def load_scene(name: str, placement_seed: int = 0) -> Scene:
    """A paper scene with its objects placed by `placement_seed`."""
    return place_objects(load_layout(name), placement_seed)
