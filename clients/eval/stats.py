"""Paired t-tests (scipy.stats.ttest_rel) over shared (episode, seed) pairs, Bonferroni."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats as sps


@dataclass(frozen=True)
class TTest:
    metric: str
    method: str
    reference: str
    n: int
    t: float
    p: float
    p_adjusted: float


def paired_t(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """t and two-sided p of ttest_rel(a, b); (nan, nan) when undefined (n < 2 or no variance)."""
    a_ = np.asarray(a, dtype=float)
    b_ = np.asarray(b, dtype=float)
    if a_.shape != b_.shape:
        raise ValueError("paired samples must have the same length")
    if a_.size < 2 or np.allclose(a_ - b_, (a_ - b_)[0]):
        return float("nan"), float("nan")
    res = sps.ttest_rel(a_, b_)
    return float(res.statistic), float(res.pvalue)


def bonferroni(pvalues: Sequence[float], m: int | None = None) -> list[float]:
    """p * m, capped at 1 (nan stays nan); m defaults to the number of p-values."""
    m = len(pvalues) if m is None else m
    return [p if math.isnan(p) else min(1.0, p * m) for p in pvalues]


def _value(r: dict[str, Any], metric: str) -> float:
    v = r[metric]
    return float(bool(v)) if isinstance(v, bool) else float(v)


def compare(
    results: dict[str, list[dict[str, Any]]],
    reference: str,
    metrics: Sequence[str] = ("success", "collisions", "safe", "spl"),
) -> list[TTest]:
    """Each method against the reference, over their shared (episode, seed) keys.

    The Bonferroni factor is the number of comparisons made (methods x metrics).
    """
    ref = {(r["episode_id"], r["seed"]): r for r in results.get(reference, [])}
    raw: list[tuple[str, str, int, float, float]] = []
    for method, rows in results.items():
        if method == reference:
            continue
        mine = {(r["episode_id"], r["seed"]): r for r in rows}
        keys = sorted(set(mine) & set(ref))
        for metric in metrics:
            a = [_value(mine[k], metric) for k in keys]
            b = [_value(ref[k], metric) for k in keys]
            t, p = paired_t(a, b) if keys else (float("nan"), float("nan"))
            raw.append((method, metric, len(keys), t, p))
    adjusted = bonferroni([x[4] for x in raw])
    return [
        TTest(metric, method, reference, n, t, p, pa)
        for (method, metric, n, t, p), pa in zip(raw, adjusted, strict=True)
    ]


@dataclass(frozen=True)
class Pairwise:
    """One pairwise comparison: a vs b on the per-episode means over seeds."""

    a: str
    b: str
    metric: str
    n: int  # episodes both rows ran (with at least one shared seed)
    mean_a: float
    mean_b: float
    t: float
    p: float
    p_adjusted: float
    finding: bool  # p_adjusted < alpha: the paired test supports the difference


def episode_means(rows: Sequence[dict[str, Any]], metric: str, seeds: set[int]) -> dict[str, float]:
    """Per episode, the metric's mean over the given seeds (success and safe as 0/1)."""
    acc: dict[str, list[float]] = {}
    for r in rows:
        if int(r["seed"]) in seeds:
            acc.setdefault(r["episode_id"], []).append(_value(r, metric))
    return {e: float(np.mean(v)) for e, v in acc.items()}


def pairwise(
    results: dict[str, list[dict[str, Any]]],
    pairs: Sequence[tuple[str, str]],
    metrics: Sequence[str] = ("success", "collisions", "spl"),
    alpha: float = 0.05,
) -> list[Pairwise]:
    """Paired t-tests of each pair of rows on the same episodes, Bonferroni over all of them.

    The unit is the episode: each row's value is its mean over the seeds both rows ran, so
    the seeds of one episode (correlated: same start, same goal) are not counted as
    independent pairs. A difference is a finding only when the adjusted p is below alpha.
    """
    raw: list[tuple[str, str, str, int, float, float, float, float]] = []
    for a, b in pairs:
        ra, rb = results.get(a, []), results.get(b, [])
        seeds = {int(r["seed"]) for r in ra} & {int(r["seed"]) for r in rb}
        for metric in metrics:
            ea, eb = episode_means(ra, metric, seeds), episode_means(rb, metric, seeds)
            keys = sorted(set(ea) & set(eb))
            xa, xb = [ea[k] for k in keys], [eb[k] for k in keys]
            t, p = paired_t(xa, xb) if keys else (float("nan"), float("nan"))
            ma = float(np.mean(xa)) if keys else float("nan")
            mb = float(np.mean(xb)) if keys else float("nan")
            raw.append((a, b, metric, len(keys), ma, mb, t, p))
    adjusted = bonferroni([x[7] for x in raw])
    return [
        Pairwise(a, b, m, n, ma, mb, t, p, pa, (not math.isnan(pa)) and pa < alpha)
        for (a, b, m, n, ma, mb, t, p), pa in zip(raw, adjusted, strict=True)
    ]
