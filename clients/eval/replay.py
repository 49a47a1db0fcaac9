"""An evaluation episode for the viewer: one row of a results file, run again and recorded.

A results row holds an episode's outcome, not its steps. Everything but the timings is a
function of (method config, episode, seed) (runner.py), so the row is run again in-process
with the viewer's hub watching the planner, and the hub's frames are the recorded run. The
rerun is checked against the row: a different outcome (the code changed since the results
were written) is reported, not hidden.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from clients.eval.harness import read_results
from clients.eval.runner import EpisodeResult, MethodConfig, load_episodes, run_episode
from clients.eval.suites import SUITES
from services.common.schemas.plan import PlanRequest, PlanResponse
from services.planner.core import embedded_planner
from services.planner.executors.local import LocalExecutor
from services.planner.viewer.frames import Frame
from services.planner.viewer.hub import ViewerHub
from services.sim.episodes import Episode

CHECKED = ("success", "steps", "collisions", "path_length_m")


class ReplayError(ValueError):
    """The results file, episode, method or seed asked for cannot be replayed."""


@dataclass
class Replay:
    row: dict[str, Any]
    result: EpisodeResult
    frames: list[Frame]
    mismatches: list[str] = field(default_factory=list)  # "steps: 38 in the file, 40 now"


def is_results_row(d: Any) -> bool:
    return isinstance(d, dict) and {"episode_id", "method", "seed", "success"} <= d.keys()


def pick_row(
    rows: Sequence[dict[str, Any]], episode_id: str | None, method: str | None, seed: int | None
) -> dict[str, Any]:
    if episode_id is None:
        ids = sorted({r["episode_id"] for r in rows})
        raise ReplayError(f"name an --episode ({len(ids)} in the file, e.g. {ids[0]})")
    found = [
        r
        for r in rows
        if r["episode_id"] == episode_id
        and (method is None or r["method"] == method)
        and (seed is None or int(r["seed"]) == seed)
    ]
    if not found:
        raise ReplayError(f"no row of episode {episode_id!r} with that method and seed")
    if len(found) > 1:
        methods = sorted({r["method"] for r in found})
        seeds = sorted({int(r["seed"]) for r in found})
        raise ReplayError(
            f"{len(found)} rows match: pick one with --method ({', '.join(methods)}) "
            f"and --seed ({', '.join(map(str, seeds))})"
        )
    return found[0]


def method_config(results: Path, name: str) -> MethodConfig:
    """The row's method: as run.json beside the results recorded it, else the suites' own."""
    manifest = results.parent / "run.json"
    if manifest.exists():
        recorded = json.loads(manifest.read_text())
        if name in recorded:
            known = {f.name for f in fields(MethodConfig)}
            given = {k: v for k, v in recorded[name].items() if k in known}
            return MethodConfig(**{**given, "name": name})
    for build in SUITES.values():
        for c in build().configs:
            if c.name == name:
                return c
    raise ReplayError(f"method {name!r} is in no suite and not in {manifest}")


def find_episode(episode_id: str, episodes_path: str | Path | None = None) -> Episode:
    for split in ("test", "val"):
        for e in load_episodes(split, path=episodes_path):
            if e.episode_id == episode_id:
                return e
    raise ReplayError(f"episode {episode_id!r} is not in the evaluation's episode set")


class _WatchedPlanner:
    """The embedded core with inline rollouts, watched by a hub."""

    def __init__(self, hub: ViewerHub, proposer: str = "heuristic") -> None:
        self._planner = embedded_planner(LocalExecutor(workers=0), proposer)
        self._planner.observer = hub
        self._loop = asyncio.new_event_loop()

    def plan(self, request: PlanRequest) -> PlanResponse:
        return self._loop.run_until_complete(self._planner.plan(request))

    def close(self) -> None:
        self._loop.close()


def rerun(
    results: str | Path,
    episode_id: str | None,
    *,
    method: str | None = None,
    seed: int | None = None,
    episodes_path: str | Path | None = None,
) -> Replay:
    path = Path(results)
    rows = [r for r in read_results(path) if is_results_row(r)]
    if not rows:
        raise ReplayError(f"{path} holds no evaluation results")
    row = pick_row(rows, episode_id, method, seed)
    config = method_config(path, row["method"])
    episode = find_episode(row["episode_id"], episodes_path)
    hub = ViewerHub(ring=10_000)
    planner = _WatchedPlanner(hub, config.proposer)
    try:
        result = run_episode(config, episode, int(row["seed"]), planner)
    finally:
        planner.close()
    now = result.to_dict()
    mismatches = [
        f"{k}: {row[k]} in the file, {now[k]} now" for k in CHECKED if k in row and row[k] != now[k]
    ]
    return Replay(row, result, hub.frames(episode.episode_id), mismatches)
