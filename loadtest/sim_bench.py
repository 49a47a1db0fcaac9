"""`foresight bench sim`: batch rollouts, facade steps and rendering, medians over runs."""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

import numpy as np

from services.common.actions import ACTION_INDEX, Action
from services.sim.controller import Controller
from services.sim.dynamics import BatchState, Statics
from services.sim.render import median_render_ms
from services.sim.rollout import candidate_uniforms, rollout_batch
from services.sim.scenes import load_scene

SCENE = "FloorPlan201"


def _median_ms(fn: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times)


def bench_batch(repeats: int = 2000) -> float:
    scene = load_scene(SCENE, 0)
    c = Controller(scene=scene, renderImage=False)
    statics = Statics.from_scene(scene)
    start: BatchState = c.world.state
    rng = np.random.default_rng(0)
    nav = [ACTION_INDEX[a] for a in (Action.MOVE_AHEAD, Action.ROTATE_LEFT, Action.ROTATE_RIGHT)]
    actions = rng.choice(nav, size=(10, 5)).astype(np.int64)
    uniforms = candidate_uniforms(0, list(range(10)), 5)
    rollout_batch(statics, start, actions, uniforms)
    return _median_ms(lambda: rollout_batch(statics, start, actions, uniforms), repeats)


def bench_facade(render: bool, steps: int, runs: int = 5) -> float:
    """Median over `runs` runs of `steps` steps each, in steps per second."""
    c = Controller(scene=SCENE, renderImage=render, renderDepthImage=render)
    names = ["MoveAhead", "RotateRight", "MoveAhead", "RotateLeft", "MoveAhead", "RotateRight"]
    rates = []
    for _ in range(runs):
        t0 = time.perf_counter()
        for i in range(steps):
            e = c.step(action=names[i % len(names)])
            if render:
                _ = e.frame, e.depth_frame
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates)


def run_sim_bench(as_json: bool, quick: bool = False) -> int:
    n = 200 if quick else 1000
    out: dict[str, Any] = {
        "batch_k10_h5_ms": bench_batch(400 if quick else 2000),
        "facade_steps_per_s": bench_facade(False, n // 5),
        "facade_render_steps_per_s": bench_facade(True, n // 20),
    }
    render = median_render_ms(load_scene(SCENE, 0), n=50)
    out["render_frame_ms"] = render["rgb_depth"]
    out["render_frame_boxes_ms"] = render["rgb_depth_boxes"]
    try:
        from loadtest.thor_bench import thor_bridge_steps_per_s
    except ModuleNotFoundError:
        out["thor_bridge_steps_per_s"] = None
    else:
        out["thor_bridge_steps_per_s"] = thor_bridge_steps_per_s()
    for key, value in out.items():
        print(f"{key:>28}: {value}")
    if as_json:
        print(json.dumps(out))
    return 0
