"""The evaluation episode set: 200 ObjectNav episodes (50 validation, 150 test).

How episodes are chosen (all draws from one generator seeded by `seed`, so the set is a pure
function of it):

1. Scenes and placements. Each of the 30 scenes gets 6 episodes, 20 of them (drawn) a 7th;
   a scene's episodes use placement seeds 0-4 once each, the extra ones drawn seeds again.
2. Splits. The 200 episodes are shuffled; the first 50 are validation, the rest test.
3. Target. Among the scene's object types that occur once in the placement (so "go to the
   cup" is unambiguous), the one used least so far in the set; ties broken by a draw. This
   keeps the 15 categories as balanced as the rooms allow.
4. Start. One quantile u ~ U(0, 1) gives a desired optimal length L* and a desired target
   distance D* from the paper's normals, N(24.3, 12.7) and N(5.7, 2.3) (the same quantile:
   longer episodes start farther away). 48 candidate starts (a free cell of the one connected
   free region, a heading multiple of 15 degrees, horizon 0, outside the success radius) are
   scored by |L - L*| / 12.7 + |D - D*| / 2.3, with L first estimated from the geodesic field
   (metres / 0.25 plus the initial turn / 15); the 3 best get an exact breadth-first count, in
   order, stopping at one that scores under 0.1, and the best counted is kept.

Room geometry is never altered to approach the paper's numbers: a 3 x 4 m bathroom cannot
offer a 5.7 m episode, and the statistics show it. Obstacle counts are measured, not aimed at.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray
from scipy.stats import norm

from services.common.actions import HEADINGS, MOVE_STEP_M, ROTATE_STEP_DEG
from services.common.categories import TYPE_TO_CATEGORY
from services.sim.layouts import ALL_SCENES, room_type
from services.sim.paths import (
    SUCCESS_RADIUS_M,
    DistanceField,
    free_space_grid,
    geodesic_field,
    shortest_action_count,
)
from services.sim.physics import angle_diff_deg, bearing_deg, circle_box_gap
from services.sim.scene import PlacedObject, SceneLayout
from services.sim.scenes import load_scene

FloatArray = NDArray[np.float64]

N_EPISODES: Final = 200
N_VALIDATION: Final = 50
PLACEMENT_SEEDS: Final = 5
OBSTACLE_RADIUS_M: Final = 0.5
N_CANDIDATES: Final = 48
N_EXACT: Final = 3
GOOD_ENOUGH: Final = 0.1  # a score this small ends the exact counts early

# Paper, section 3: mean and standard deviation.
PAPER_STATS: Final[dict[str, tuple[float, float]]] = {
    "optimal_actions": (24.3, 12.7),
    "obstacles": (4.2, 2.1),
    "target_distance_m": (5.7, 2.3),
}


@dataclass(frozen=True)
class Episode:
    """One ObjectNav episode: go from the start pose to within 0.5 m of the target."""

    episode_id: str
    split: str  # "validation" or "test"
    scene: str
    room_type: str
    placement_seed: int
    target_type: str  # AI2-THOR objectType
    target_id: str
    target_position: tuple[float, float, float]
    start_x: float
    start_z: float
    start_heading: float  # degrees, multiple of 15
    start_horizon: float
    optimal_actions: int  # shortest_action_count from the start pose
    geodesic_m: float  # free-space metres from the start to the success disc
    euclidean_m: float  # straight-line (x, z) metres from the start to the target
    obstacles: int  # see `count_obstacles`

    @property
    def category(self) -> str:
        return TYPE_TO_CATEGORY[self.target_type]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["target_position"] = list(self.target_position)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Episode:
        data = dict(d)
        data["target_position"] = tuple(float(v) for v in data["target_position"])
        return cls(**data)


def count_obstacles(
    layout: SceneLayout,
    route: FloatArray,
    *,
    exclude: Iterable[str] = (),
    radius: float = OBSTACLE_RADIUS_M,
) -> int:
    """Distinct non-wall blocking boxes whose footprint comes within `radius` of the route.

    The route is the geodesic shortest route (`DistanceField.route`, the path of the agent's
    centre) resampled every 5 cm; a box counts once however long the route runs beside it.
    Walls (outer and partition) are not obstacles, and neither are the boxes in `exclude`
    (the target's own receptacle, which every route ends beside).
    """
    skip = set(exclude)
    boxes = [b for b in layout.blocking if b.object_type != "Wall" and b.object_id not in skip]
    if not boxes or route.shape[0] == 0:
        return 0
    pts = _resample(route, 0.05)
    fp = np.array([[b.xmin, b.zmin, b.xmax, b.zmax] for b in boxes])
    near = circle_box_gap(pts, fp).min(axis=0) <= radius
    return int(near.sum())


def _resample(route: FloatArray, step: float) -> FloatArray:
    """The route's vertices and points every `step` metres (or closer) along its segments."""
    if route.shape[0] < 2:
        return route
    seg = route[1:] - route[:-1]
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(np.int64))
    which = np.repeat(np.arange(seg.shape[0]), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + 1
    t = (k / np.repeat(n, n))[:, None]
    return np.concatenate([route[:1], route[which] + seg[which] * t])


@lru_cache(maxsize=8)
def _build(
    seed: int, scenes: tuple[str, ...], n_episodes: int, n_validation: int
) -> tuple[Episode, ...]:
    rng = np.random.default_rng([seed, 20240601])
    slots = _scene_slots(rng, scenes, n_episodes)
    order = rng.permutation(len(slots))
    splits = ["validation" if i < n_validation else "test" for i in range(len(slots))]
    used: Counter[str] = Counter()
    fields: dict[tuple[str, int, str], DistanceField] = {}
    episodes: list[Episode] = []
    counters = {"validation": 0, "test": 0}
    for rank, slot in enumerate(order):
        scene_name, pseed = slots[int(slot)]
        split = splits[rank]
        ep = _make_episode(scene_name, pseed, split, counters[split], rng, used, fields)
        counters[split] += 1
        used[ep.target_type] += 1
        episodes.append(ep)
    return tuple(episodes)


def build_episodes(
    seed: int = 0,
    *,
    scenes: Sequence[str] = ALL_SCENES,
    n_episodes: int = N_EPISODES,
    n_validation: int = N_VALIDATION,
) -> list[Episode]:
    """The episode set (validation first, then test); cached per arguments.

    The defaults are the paper's set. A subset of scenes or a smaller count gives a quick set
    built by the same rule (for tests and smoke runs); it is not a prefix of the full set.
    """
    for name in scenes:
        room_type(name)  # ValueError for a scene not in the paper
    if not 0 <= n_validation <= n_episodes or n_episodes < 1 or not scenes:
        raise ValueError(
            f"need 0 <= n_validation <= n_episodes, n_episodes >= 1 and some scenes; got "
            f"n_episodes={n_episodes}, n_validation={n_validation}, {len(scenes)} scenes"
        )
    return list(_build(seed, tuple(scenes), n_episodes, n_validation))


def _scene_slots(
    rng: np.random.Generator, scenes: tuple[str, ...], n_episodes: int
) -> list[tuple[str, int]]:
    """(scene, placement seed) per episode: scenes as evenly as possible, seeds 0-4 in turn."""
    per_scene = n_episodes // len(scenes)
    extra = set(rng.permutation(len(scenes))[: n_episodes - per_scene * len(scenes)])
    slots: list[tuple[str, int]] = []
    for i, name in enumerate(scenes):
        k = per_scene + (1 if i in extra else 0)
        seeds = list(range(PLACEMENT_SEEDS)) * (k // PLACEMENT_SEEDS)
        rest = k - len(seeds)
        seeds += sorted(int(s) for s in rng.choice(PLACEMENT_SEEDS, rest, replace=False))
        slots += [(name, s) for s in seeds]
    return slots


def _pick_target(
    objects: Sequence[PlacedObject], rng: np.random.Generator, used: Counter[str]
) -> PlacedObject:
    counts = Counter(o.object_type for o in objects)
    single = [o for o in objects if counts[o.object_type] == 1] or list(objects)
    low = min(used[o.object_type] for o in single)
    best = [o for o in single if used[o.object_type] == low]
    return best[int(rng.integers(len(best)))]


def _make_episode(
    scene_name: str,
    pseed: int,
    split: str,
    index: int,
    rng: np.random.Generator,
    used: Counter[str],
    fields: dict[tuple[str, int, str], DistanceField],
) -> Episode:
    scene = load_scene(scene_name, pseed)
    layout = scene.layout
    target = _pick_target(scene.objects, rng, used)
    goal = np.array([target.x, target.z])
    key = (scene_name, pseed, target.object_id)
    if key not in fields:
        fields[key] = geodesic_field(layout, goal, success_radius=SUCCESS_RADIUS_M)
    field = fields[key]
    u = float(rng.uniform(0.01, 0.99))
    l_mean, l_std = PAPER_STATS["optimal_actions"]
    d_mean, d_std = PAPER_STATS["target_distance_m"]
    want_l = float(np.clip(norm.ppf(u, l_mean, l_std), 4.0, 90.0))
    want_d = float(np.clip(norm.ppf(u, d_mean, d_std), 0.6, 15.0))

    grid = free_space_grid(layout)
    cells = grid.centres()[grid.free]
    geo_all = field.at(cells)
    ok = np.isfinite(geo_all) & (geo_all > 0)
    pool = cells[ok]
    pick = rng.choice(pool.shape[0], size=min(N_CANDIDATES, pool.shape[0]), replace=False)
    starts = np.round(pool[pick], 3)
    headings = rng.integers(0, HEADINGS, size=starts.shape[0]) * ROTATE_STEP_DEG
    geo = field.at(starts)
    est = geo / MOVE_STEP_M + _initial_turn(field, starts, headings) / ROTATE_STEP_DEG
    euclid = np.hypot(*(starts - goal).T)
    d_err = np.abs(euclid - want_d) / d_std
    best: tuple[float, int, int] | None = None
    for i in np.argsort(np.abs(est - want_l) / l_std + d_err, kind="stable")[:N_EXACT]:
        n = shortest_action_count(layout, starts[i], float(headings[i]), goal)
        if n is None:
            continue
        score = abs(n - want_l) / l_std + float(d_err[i])
        if best is None or score < best[0]:
            best = (score, int(i), n)
        if best[0] < GOOD_ENOUGH:
            break
    if best is None:
        raise RuntimeError(f"no reachable start for {target.object_id} in {scene_name}")
    _, i, n_actions = best
    start = starts[i]
    route = field.route(start)
    exclude = () if target.receptacle_id is None else (target.receptacle_id,)
    prefix = "val" if split == "validation" else "test"
    return Episode(
        episode_id=f"{prefix}-{index:03d}-{scene_name}-s{pseed}-{target.object_type}",
        split=split,
        scene=scene_name,
        room_type=layout.room_type,
        placement_seed=pseed,
        target_type=target.object_type,
        target_id=target.object_id,
        target_position=(target.x, target.y, target.z),
        start_x=float(start[0]),
        start_z=float(start[1]),
        start_heading=float(headings[i]),
        start_horizon=0.0,
        optimal_actions=n_actions,
        geodesic_m=round(float(geo[i]), 3),
        euclidean_m=round(float(np.hypot(*(start - goal))), 3),
        obstacles=count_obstacles(layout, route, exclude=exclude),
    )


def _initial_turn(field: DistanceField, starts: FloatArray, headings: FloatArray) -> FloatArray:
    """Degrees to turn from each heading toward the start of its geodesic route."""
    turns = np.zeros(starts.shape[0])
    for k, s in enumerate(starts):
        route = field.route(s, max_m=0.75)  # vertices a cell apart, then a straight final leg
        d = np.hypot(*(route - s).T)
        far = np.flatnonzero(d >= 0.75)
        ahead = route[far[0]] if far.size else route[-1]
        turns[k] = abs(float(angle_diff_deg(bearing_deg(s, ahead), headings[k])))
    return turns


def episode_stats(episodes: Sequence[Episode]) -> dict[str, Any]:
    """Means and (population) standard deviations beside the paper's, and the counts."""

    def ms(values: list[float]) -> dict[str, float]:
        a = np.asarray(values, dtype=np.float64)
        if a.size == 0:
            return {"mean": float("nan"), "std": float("nan")}
        return {"mean": float(a.mean()), "std": float(a.std())}

    return {
        "count": len(episodes),
        "optimal_actions": ms([e.optimal_actions for e in episodes]),
        "obstacles": ms([e.obstacles for e in episodes]),
        "target_distance_m": ms([e.euclidean_m for e in episodes]),
        "geodesic_m": ms([e.geodesic_m for e in episodes]),
        "splits": dict(Counter(e.split for e in episodes)),
        "room_types": dict(Counter(e.room_type for e in episodes)),
        "categories": dict(Counter(e.category for e in episodes)),
        "paper": {k: {"mean": m, "std": s} for k, (m, s) in PAPER_STATS.items()},
    }


def write_jsonl(path: str | Path, episodes: Iterable[Episode]) -> None:
    with Path(path).open("w", encoding="utf-8") as f:
        for e in episodes:
            f.write(json.dumps(e.to_dict(), sort_keys=True) + "\n")


def read_jsonl(path: str | Path) -> list[Episode]:
    with Path(path).open(encoding="utf-8") as f:
        return [Episode.from_dict(json.loads(line)) for line in f if line.strip()]
