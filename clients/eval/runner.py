"""Run one evaluation episode in-process (or against a planner over HTTP).

The loop is the closed-loop agent's (clients/agent/loop.py, the only one): observe the
simulator, ask the planner for an action, step the simulator, until the agent's centre is
within 0.5 m (x, z) of ANY instance of the target type or 100 steps have passed. A collision is
a MoveAhead that fails. This module adds the episode set and the diagnostics the failure rules
read, gathered from each step.

Everything but the timings is a function of (method config, episode, seed): see
ClosedLoopAgent.
"""

from __future__ import annotations

import asyncio
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from clients.agent.client import PlannerClient
from clients.agent.loop import MAX_STEPS, ClosedLoopAgent, Step
from clients.eval.collisions import CollisionAudit
from clients.eval.failures import classify
from clients.eval.metrics import spl as spl_of
from services.common.schemas.plan import DEFAULT_BELIEF, PlanRequest, PlanResponse, Weights
from services.sim.episodes import Episode, build_episodes, read_jsonl, write_jsonl
from services.sim.paths import SUCCESS_RADIUS_M, geodesic_field
from services.sim.scenes import load_layout

LOOKING_FRAMES = (160, 120)  # (w, h): the frames a looking row's agent sends (docs/planner.md)
FALSE_BELIEF_M = 1.0  # a believed target farther than this from every real instance is false

_DEFAULT_WEIGHTS = Weights()
SPLITS = {"val": "validation", "validation": "validation", "test": "test"}


@dataclass(frozen=True)
class MethodConfig:
    """One row of a table: a planning method with its K, H and weights."""

    name: str
    method: str = "counterfactual"
    k: int = 10
    h: int = 5
    w_collision: float = _DEFAULT_WEIGHTS.collision
    w_goal: float = _DEFAULT_WEIGHTS.goal
    w_likelihood: float = _DEFAULT_WEIGHTS.likelihood
    w_exploration: float = _DEFAULT_WEIGHTS.exploration
    temperature: float | None = None
    belief: str = DEFAULT_BELIEF  # what the rollouts know of the static scene (PlanRequest)
    avoid_first_collision: bool = True  # PlanRequest.avoid_first_collision
    # The in-process planner's proposer (services/common/settings.py, EmbeddedProposer): a
    # `looking` row's agent sends its camera frames (LOOKING_FRAMES) with every step.
    proposer: str = "heuristic"

    @property
    def frames(self) -> tuple[int, int] | None:
        return LOOKING_FRAMES if self.proposer == "looking" else None

    @property
    def weights(self) -> Weights:
        return Weights(
            collision=self.w_collision,
            goal=self.w_goal,
            likelihood=self.w_likelihood,
            exploration=self.w_exploration,
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class EpisodeResult:
    method: str  # MethodConfig.name
    episode_id: str
    seed: int
    success: bool
    collisions: int
    safe: bool
    steps: int
    path_length_m: float
    shortest_path_m: float
    spl: float
    plan_ms: float  # mean planning time per step (a timing: not deterministic)
    stage_ms: dict[str, float]  # mean perceive/propose/simulate/score/total ms per step
    failure: str | None  # None for a success
    diagnostics: dict[str, Any] = field(default_factory=dict)
    split: str = ""
    # Added later; rows written before them load with these defaults (None: not recorded).
    sim_steps_per_plan: float | None = None  # simulated actions per planning call (rollouts x H)
    collision_causes: dict[str, Any] | None = None  # clients/eval/collisions.py

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.method, self.episode_id, self.seed)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EpisodeResult:
        return cls(**d)


# --- episodes ---------------------------------------------------------------------------------


def _cache_path(seed: int) -> Path:
    root = os.environ.get("FORESIGHT_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "foresight"
    )
    return Path(root) / f"episodes-{seed}.jsonl"


def load_episodes(
    split: str = "test", limit: int | None = None, path: str | Path | None = None, seed: int = 0
) -> list[Episode]:
    """The evaluation episodes of a split, built once and cached as JSONL (building takes ~30 s)."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid: val, test")
    if path is not None:
        episodes = read_jsonl(path)
    else:
        cache = _cache_path(seed)
        try:
            episodes = read_jsonl(cache)
        except (OSError, ValueError, KeyError, TypeError):
            episodes = build_episodes(seed)
            try:
                cache.parent.mkdir(parents=True, exist_ok=True)
                tmp = cache.with_suffix(f".tmp{os.getpid()}")
                write_jsonl(tmp, episodes)
                os.replace(tmp, cache)
            except OSError:
                pass
    chosen = [e for e in episodes if e.split == SPLITS[split]]
    if limit is not None:
        chosen = _spread(chosen, limit)
    return chosen


def _spread(episodes: Sequence[Episode], n: int) -> list[Episode]:
    """n episodes spread evenly over the list (so a subset covers several scenes)."""
    if n >= len(episodes):
        return list(episodes)
    idx = np.linspace(0, len(episodes) - 1, n).round().astype(int)
    return [episodes[i] for i in sorted(set(idx.tolist()))]


# --- planners ---------------------------------------------------------------------------------


class StepPlanner(Protocol):
    """What runs an episode's steps: PlannerClient (over HTTP) or InProcessPlanner."""

    def plan(self, request: PlanRequest, /) -> PlanResponse: ...


class InProcessPlanner:
    """The embedded planning core with inline rollouts (one per worker process)."""

    def __init__(self, proposer: str = "heuristic") -> None:
        from services.planner.core import embedded_planner
        from services.planner.executors.local import LocalExecutor

        self._planner = embedded_planner(LocalExecutor(workers=0), proposer)

    def plan(self, request: PlanRequest) -> PlanResponse:
        return asyncio.run(self._planner.plan(request))


# One planner per worker process, URL and proposer, built on first use and kept for the
# episodes that process runs (like the local executor's per-process simulator): building one
# per episode would rebuild scene caches and HTTP connections every time.
_PLANNERS: dict[tuple[str | None, str], StepPlanner] = {}


def get_planner(planner_url: str | None = None, proposer: str = "heuristic") -> StepPlanner:
    """The in-process core with that embedded proposer, or a PlannerClient for a running
    planner service at planner_url (which uses its own proposer)."""
    key = (planner_url, "" if planner_url else proposer)
    if key not in _PLANNERS:
        _PLANNERS[key] = (
            PlannerClient(planner_url, timeout_s=60.0)
            if planner_url
            else InProcessPlanner(proposer)
        )
    return _PLANNERS[key]


# --- one episode ---------------------------------------------------------------------------


def _xz(agent: dict[str, Any]) -> tuple[float, float]:
    return float(agent["position"]["x"]), float(agent["position"]["z"])


class _Diagnostics:
    """What the failure rules need, read from each step of the agent's loop (its hook)."""

    def __init__(self, targets: Sequence[tuple[float, float]], geodesic: Any, shortest: float):
        self.targets = targets
        self.geodesic = geodesic
        self.stage_sum = dict.fromkeys(
            ("perceive_ms", "propose_ms", "simulate_ms", "score_ms", "total_ms"), 0.0
        )
        self.path_len = 0.0
        self.failed_moves: list[bool] = []
        self.poses: list[tuple[int, int, int]] = []
        self.geo_trace: list[float] = [shortest]
        self.believed_ever = False
        self.false_belief = False
        self.unseen_fixture_hits = 0
        self.degraded: set[str] = set()

    def __call__(self, step: Step) -> None:
        resp, target_type = step.response, step.request.goal.object_type
        for k in self.stage_sum:
            self.stage_sum[k] += float(getattr(resp.timing, k))
        self.degraded.update(d.value for d in resp.degraded)
        for b in resp.belief:
            if b.object_type == target_type:
                self.believed_ever = True
                nearest = min(
                    math.hypot(b.position.x - tx, b.position.z - tz) for tx, tz in self.targets
                )
                if nearest > FALSE_BELIEF_M:
                    self.false_belief = True
        agent = step.event.metadata["agent"]
        before, after = _xz(step.before), _xz(agent)
        self.path_len += math.hypot(after[0] - before[0], after[1] - before[1])
        if step.collided and _unseen_fixture(step):
            self.unseen_fixture_hits += 1
        self.failed_moves.append(step.collided)
        self.poses.append(
            (
                math.floor(after[0] / 0.25),
                math.floor(after[1] / 0.25),
                round(float(agent["rotation"]["y"]) / 15.0) % 24,
            )
        )
        self.geo_trace.append(self.geodesic(after))


def run_episode(
    config: MethodConfig,
    episode: Episode,
    seed: int,
    planner: StepPlanner | None = None,
    max_steps: int = MAX_STEPS,
) -> EpisodeResult:
    if planner is None:
        planner = get_planner(None, config.proposer)
    agent = ClosedLoopAgent(
        scene=episode.scene,
        placement_seed=episode.placement_seed,
        target_type=episode.target_type,
        target_id=episode.target_id,
        start={
            "x": episode.start_x,
            "z": episode.start_z,
            "rotation": episode.start_heading,
            "horizon": episode.start_horizon,
        },
        method=config.method,
        k=config.k,
        h=config.h,
        seed=seed,
        max_steps=max_steps,
        episode_id=episode.episode_id,
        weights=config.weights,
        temperature=config.temperature,
        extra={
            "belief": config.belief,
            "avoid_first_collision": config.avoid_first_collision,
        },
        frames=config.frames,
    )
    targets = [
        (float(o["position"]["x"]), float(o["position"]["z"]))
        for o in agent.controller.last_event.metadata["objects"]
        if o["objectType"] == episode.target_type
    ]
    if not targets:
        targets = [(episode.target_position[0], episode.target_position[2])]
    layout = load_layout(episode.scene)
    fields = [geodesic_field(layout, t, success_radius=SUCCESS_RADIUS_M) for t in targets]

    def geodesic(xz: tuple[float, float]) -> float:
        p = np.asarray(xz, dtype=np.float64).reshape(1, 2)
        return float(min(f.at(p)[0] for f in fields))

    shortest = geodesic((episode.start_x, episode.start_z))
    diag = _Diagnostics(targets, geodesic, shortest)
    audit = CollisionAudit()
    while not agent.done:
        request = agent.request()
        step = agent.apply(request, planner.plan(request), 0.0)
        diag(step)
        audit(step)
    run = agent.run
    facts = {
        "failed_moves_last10": int(sum(diag.failed_moves[-10:])),
        "max_pose_visits": int(max(_counts(diag.poses).values(), default=0)),
        "min_geodesic_m": float(min(diag.geo_trace)),
        "horizon_m": float(config.h * 0.25),
        "target_believed": diag.believed_ever,
        "false_belief": diag.false_belief,
        # a collision the chosen rollout had predicted free (clients/eval/collisions.py)
        "sim_mismatches": audit.counts["not_predicted"],
        "unseen_fixture_collisions": diag.unseen_fixture_hits,
        "degraded": sorted(diag.degraded),
    }
    n = max(run.steps, 1)
    stage = {k: round(v / n, 3) for k, v in diag.stage_sum.items()}
    return EpisodeResult(
        method=config.name,
        episode_id=episode.episode_id,
        seed=seed,
        success=bool(run.success),
        collisions=run.collisions,
        safe=run.collisions == 0,
        steps=run.steps,
        path_length_m=round(diag.path_len, 6),
        shortest_path_m=round(shortest, 6),
        spl=round(spl_of(run.success, shortest, diag.path_len), 6),
        plan_ms=stage["total_ms"],
        stage_ms=stage,
        failure=None if run.success else classify(facts),
        diagnostics=facts,
        split=episode.split,
        sim_steps_per_plan=audit.sim_steps_per_plan,
        collision_causes=audit.summary(),
    )


def _unseen_fixture(step: Step) -> bool:
    """The world's collision was with furniture not in the planner's map at that step."""
    hit = step.event.metadata.get("collidedObjects") or []
    known = {b.object_id for b in step.response.belief}
    layout = load_layout(step.request.scene.name)
    return any(h in layout.fixture_ids and h not in known for h in hit)


def _counts(items: Sequence[Any]) -> dict[Any, int]:
    out: dict[Any, int] = {}
    for it in items:
        out[it] = out.get(it, 0) + 1
    return out
