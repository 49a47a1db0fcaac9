"""SPL and aggregation across seeds, as in the paper's tables.

SPL (Anderson et al. 2018) per episode: S * L / max(P, L), with S the success indicator, L the
shortest path length in metres from the start to the goal region and P the path the agent
actually took, in metres. A success with L == P == 0 (started inside the goal) scores 1.

Aggregation: for each seed, the metric over that seed's episodes (a rate in percent, or a mean);
the table cell is the mean over seeds and the standard deviation ACROSS SEEDS (ddof=1 when
there are at least two seeds, else 0), which is what the paper reports in parentheses.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

METRICS = ("success", "collisions", "safe", "steps", "spl", "plan_ms")
LABELS = {
    "success": "Succ.(%)",
    "collisions": "Coll.",
    "safe": "Safe.(%)",
    "steps": "Steps",
    "spl": "SPL",
    "plan_ms": "ms/step",
}


def spl(success: bool, shortest_m: float, path_m: float) -> float:
    if not success:
        return 0.0
    if not math.isfinite(shortest_m):
        return 0.0
    denom = max(path_m, shortest_m)
    if denom <= 0.0:
        return 1.0
    return float(shortest_m / denom)


def _get(r: Any, name: str) -> Any:
    return r[name] if isinstance(r, dict) else getattr(r, name)


def per_seed_value(results: Sequence[Any], metric: str) -> float:
    """One seed's value of a metric over its episodes (nan when undefined)."""
    if not results:
        return float("nan")
    if metric in ("success", "safe"):
        return 100.0 * float(np.mean([bool(_get(r, metric)) for r in results]))
    if metric == "steps":  # steps to goal, successful episodes only
        vals = [_get(r, "steps") for r in results if _get(r, "success")]
        return float(np.mean(vals)) if vals else float("nan")
    return float(np.mean([float(_get(r, metric)) for r in results]))


def mean_std(values: Iterable[float]) -> tuple[float, float]:
    vals = np.asarray([v for v in values if not math.isnan(v)], dtype=float)
    if vals.size == 0:
        return float("nan"), float("nan")
    std = float(np.std(vals, ddof=1)) if vals.size > 1 else 0.0
    return float(np.mean(vals)), std


def aggregate(results: Sequence[Any]) -> dict[str, tuple[float, float]]:
    """{metric: (mean across seeds, std across seeds)} for one method's results."""
    by_seed: dict[int, list[Any]] = {}
    for r in results:
        by_seed.setdefault(int(_get(r, "seed")), []).append(r)
    out: dict[str, tuple[float, float]] = {}
    for m in METRICS:
        out[m] = mean_std(per_seed_value(by_seed[s], m) for s in sorted(by_seed))
    out["n"] = (float(len(results)), float(len(by_seed)))
    return out


def stage_breakdown(results: Sequence[Any]) -> dict[str, float]:
    """Mean per-step ms of each planning stage over the episodes."""
    keys = ("perceive_ms", "propose_ms", "simulate_ms", "score_ms", "total_ms")
    if not results:
        return {k: float("nan") for k in keys}
    return {k: float(np.mean([_get(r, "stage_ms").get(k, 0.0) for r in results])) for k in keys}


def mean_se(values: Iterable[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (std ddof=1 / sqrt(n)); SE is nan below two values."""
    vals = np.asarray([v for v in values if not math.isnan(v)], dtype=float)
    if vals.size == 0:
        return float("nan"), float("nan")
    se = float(np.std(vals, ddof=1) / math.sqrt(vals.size)) if vals.size > 1 else float("nan")
    return float(np.mean(vals)), se


def seed_se(results: Sequence[Any], metric: str) -> tuple[float, float]:
    """(mean over the seeds' values, SE across seeds) of one method's metric."""
    by_seed: dict[int, list[Any]] = {}
    for r in results:
        by_seed.setdefault(int(_get(r, "seed")), []).append(r)
    return mean_se(per_seed_value(by_seed[s], metric) for s in sorted(by_seed))


def sim_steps_per_plan(results: Sequence[Any]) -> float:
    """Mean simulated actions per planning call over all of a method's steps (nan when no row
    recorded it: results written before the field existed)."""
    rows = [r for r in results if _get_or_none(r, "sim_steps_per_plan") is not None]
    steps = sum(int(_get(r, "steps")) for r in rows)
    if not rows or steps == 0:
        return float("nan")
    return sum(float(_get(r, "sim_steps_per_plan")) * int(_get(r, "steps")) for r in rows) / steps


def _get_or_none(r: Any, name: str) -> Any:
    return r.get(name) if isinstance(r, dict) else getattr(r, name, None)
