"""The markdown report: the paper's layout, with the paper's number beside ours in every cell."""

from __future__ import annotations

import math
import platform
import shlex
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from clients.eval.collisions import CAUSES, cause_counts, weighted_deltas
from clients.eval.failures import CATEGORIES, breakdown
from clients.eval.metrics import LABELS, aggregate, sim_steps_per_plan, stage_breakdown
from clients.eval.noise import pairwise_lines, seed_noise_lines
from clients.eval.plots import bar_chart, ksweep_plot
from clients.eval.selection import rank_configs
from clients.eval.stats import compare
from clients.eval.suites import PAPER_KSWEEP_SUCCESS, Suite
from services.sim.episodes import PAPER_STATS, Episode, episode_stats

TABLE_METRICS = ("success", "collisions", "safe", "steps", "spl")
_FMT = {"success": "{:.1f}", "collisions": "{:.1f}", "safe": "{:.1f}", "steps": "{:.1f}", "spl": "{:.2f}"}  # noqa: E501  # fmt: skip
PACKAGES = ("foresight", "numpy", "scipy", "matplotlib", "pydantic", "tqdm", "httpx")


def _num(fmt: str, v: float) -> str:
    return "n/a" if v is None or math.isnan(v) else fmt.format(v)


def cell(metric: str, ours: tuple[float, float], paper: tuple[float, float] | None) -> str:
    """'61.3(2.0) (paper 75.3(1.8))': ours mean(std across seeds), then the paper's."""
    f = _FMT.get(metric, "{:.2f}")
    s = f"{_num(f, ours[0])}({_num(f, ours[1])})"
    if paper is not None:
        pm, ps = paper
        ptxt = _num(f, pm) if math.isnan(ps) else f"{_num(f, pm)}({_num(f, ps)})"
        s += f" (paper {ptxt})"
    return s


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def render(
    suite: Suite,
    results: Sequence[dict[str, Any]],
    episodes: Sequence[Episode],
    split: str,
    seeds: Sequence[int],
    elapsed_s: float | None = None,
    command: str | None = None,
    plots: Sequence[str] = (),
) -> str:
    groups: dict[str, list[dict[str, Any]]] = {c.name: [] for c in suite.configs}
    for r in results:
        groups.setdefault(r["method"], []).append(r)
    aggs = {name: aggregate(rows) for name, rows in groups.items() if rows}
    lines = [f"# Evaluation report: {suite.name}", ""]
    expected = len(suite.configs) * len(episodes) * len(seeds)
    if len(results) < expected:
        lines += [
            f"**{expected - len(results)} of {expected} results are missing** (an interrupted "
            "run: rerun the same command to complete it). Every figure below is over the "
            "results present.",
            "",
        ]
    lines.append(
        f"{len(episodes)} {split} episodes x {len(seeds)} seed(s) ({', '.join(map(str, seeds))}); "
        f"cells are mean(std across seeds) with the paper's number beside ours (— where the "
        f"paper has no such row); sim steps/plan is the mean number of simulated actions per "
        f"planning call (the planner's rollouts x H; n/a for results recorded before it was). "
        f"The paper averages 150 test episodes x 3 seeds on AI2-THOR with LLaVA-13B; we run the "
        f"embedded simulator with the oracle detector and the heuristic proposer (the rows marked "
        f"'(looking)': the proposer that reads the camera frames), planning in the perceived map "
        f"unless a row says otherwise, so differences from the paper are findings, not failures."
    )
    lines.append("")
    head = ["Method", *[LABELS[m] for m in TABLE_METRICS], "ms/step", "sim steps/plan"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for c in suite.configs:
        if c.name not in aggs:
            continue
        a = aggs[c.name]
        paper = suite.paper.get(c.name, {})
        row = [c.name] + [cell(m, a[m], paper.get(m)) for m in TABLE_METRICS]
        if suite.paper and c.name not in suite.paper:
            row = [row[0], *(f"{x} (paper —)" for x in row[1:])]
        row.append(_num("{:.1f}", a["plan_ms"][0]))
        row.append(_num("{:.1f}", sim_steps_per_plan(groups[c.name])))
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    if suite.name == "grid":
        lines += _weight_selection(suite, aggs)
    # differences stated plainly
    ref = aggs.get(suite.reference)
    if suite.paper:
        lines.append("## Where we differ from the paper")
        lines.append("")
        for c in suite.configs:
            if c.name not in aggs or c.name not in suite.paper:
                continue
            ours = aggs[c.name]["success"][0]
            pm = suite.paper[c.name].get("success", (float("nan"), 0))[0]
            if not math.isnan(ours) and not math.isnan(pm):
                lines.append(
                    f"- {c.name}: success {ours:.1f}% vs the paper's {pm:.1f}% "
                    f"({ours - pm:+.1f} points)."
                )
        lines.append("")
    names = [c.name for c in suite.configs]
    lines += seed_noise_lines(names, groups)
    lines += pairwise_lines(suite.pairs, groups)
    lines += _collision_lines(suite, groups)
    # statistics
    tests = compare(groups, suite.reference) if ref is not None else []
    if tests:
        lines += [
            f"## Paired t-tests vs {suite.reference}",
            "",
            "scipy.stats.ttest_rel over the same (episode, seed) pairs; p Bonferroni-corrected "
            f"over all {len(tests)} comparisons.",
            "",
            "| Method | Metric | n | t | p (adjusted) |",
            "|---|---|---|---|---|",
        ]
        for t in tests:
            lines.append(
                f"| {t.method} | {t.metric} | {t.n} | {_num('{:.2f}', t.t)} | "
                f"{_num('{:.3g}', t.p_adjusted)} |"
            )
        lines += ["", "Paper: Ours(K=10) vs Greedy, success t = 3.42, collisions t = 4.18, "
                  "all p < 0.01.", ""]  # fmt: skip
    # timing breakdown
    lines += [
        "## Planning time per step (ms, mean over episodes)",
        "",
        "| Method | perceive | propose | simulate | score | total |",
        "|---|---|---|---|---|---|",
    ]
    for c in suite.configs:
        if groups.get(c.name):
            b = stage_breakdown(groups[c.name])
            lines.append(
                f"| {c.name} | " + " | ".join(_num("{:.2f}", b[k]) for k in
                ("perceive_ms", "propose_ms", "simulate_ms", "score_ms", "total_ms")) + " |"
            )  # fmt: skip
    lines += ["", "Paper (K=10, A6000): 3.32 s per step (LLM 0.88 s, simulation 2.3 s).", ""]
    # failures
    lines += [
        "## Failure categories (rules in clients/eval/failures.py)",
        "",
        "| Method | failures | " + " | ".join(CATEGORIES) + " |",
        "|---|---|" + "---|" * len(CATEGORIES),
    ]
    for c in suite.configs:
        rows = groups.get(c.name) or []
        if rows:
            counts = breakdown(rows)
            n = sum(counts.values())
            lines.append(
                f"| {c.name} | {n} | " + " | ".join(str(counts[k]) for k in CATEGORIES) + " |"
            )
    lines += [
        "",
        "Paper: of 37 failures with K=10, 40.5% simulation mismatch, 27.0% insufficient horizon, "
        "18.9% perception, 13.5% heuristic limits; greedy's 49: 44.9% collision deadlock, "
        "30.6% loops.",
        "",
    ]
    # episode statistics
    st = episode_stats(list(episodes)) if episodes else None
    if st is not None:
        lines += [
            "## Episode statistics",
            "",
            "| Statistic | ours | paper |",
            "|---|---|---|",
        ]
        for key, label in (
            ("optimal_actions", "optimal length (steps)"),
            ("obstacles", "obstacles"),
            ("target_distance_m", "target distance (m)"),
        ):
            pm, ps = PAPER_STATS[key]
            o = st[key]
            lines.append(f"| {label} | {o['mean']:.1f} ± {o['std']:.1f} | {pm:.1f} ± {ps:.1f} |")
        lines.append("")
    for p in plots:
        lines.append(f"![{Path(p).stem}]({Path(p).name})")
    lines += ["", "## Provenance", ""]
    cmd = command or " ".join(shlex.quote(a) for a in sys.argv)
    lines.append(f"Command: `{cmd}`")
    if elapsed_s is not None:
        lines.append(f"Wall time: {elapsed_s:.1f} s")
    lines.append("")
    for k, v in versions().items():
        lines.append(f"- {k}: {v}")
    lines.append("")
    return "\n".join(lines)


def _collision_lines(suite: Suite, groups: dict[str, list[dict[str, Any]]]) -> list[str]:
    counted = {c.name: cause_counts(groups.get(c.name) or []) for c in suite.configs}
    if not any(counted.values()):
        return []  # results recorded before the causes were
    lines = [
        "## Why the agent collided (rules in clients/eval/collisions.py)",
        "",
        "Every real collision of the chosen action (a MoveAhead that failed in the world), by "
        "what the planner knew: not predicted (its simulated first step was free), every "
        "candidate collided (every simulated candidate's first step collided too), score "
        "preferred it (a candidate with a free first step existed and scored lower), method "
        "preferred it (such a candidate scored higher, but the method's rule chose: MCTS "
        "acts on the most visited root action), "
        "unsimulated (greedy, random: nothing was simulated).",
        "",
        "| Method | collisions | " + " | ".join(c.replace("_", " ") for c in CAUSES) + " |",
        "|---|---|" + "---|" * len(CAUSES),
    ]
    for c in suite.configs:
        counts = counted.get(c.name)
        if counts:
            total = sum(counts.values())
            lines.append(
                f"| {c.name} | {total} | " + " | ".join(str(counts[k]) for k in CAUSES) + " |"
            )
    rows = []
    for c in suite.configs:
        n, d, later = weighted_deltas(groups.get(c.name) or [], c.weights)
        if n:
            rows.append(
                f"| {c.name} | {n} | {d['collision']:+.3f} | {d['goal_progress']:+.3f} | "
                f"{d['likelihood']:+.3f} | {d['exploration']:+.3f} | {later} | "
                f"{d['severity 1']:.0f} / {d['severity 0.5']:.0f} / {d['severity 0.2']:.0f} |"
            )
    if rows:
        lines += [
            "",
            "When the score preferred a colliding candidate: the mean of each weighted term of "
            "the chosen candidate minus that of the best candidate with a free first step (what "
            "each term added to the chosen one's lead; the collision column is -w1 x the "
            "difference, negative when the chosen one collided more), and in how many of them "
            "the alternative collided later in its own rollout.",
            "",
            "| Method | score preferred | collision | goal progress | likelihood | exploration "
            "| alternative collided later | first bump wall / furniture / small |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    return [*lines, ""]


def _weight_selection(suite: Suite, aggs: dict[str, dict[str, tuple[float, float]]]) -> list[str]:
    ranked = rank_configs(suite.configs, aggs)
    if not ranked:
        return []
    best = ranked[0]
    place = next((i + 1 for i, c in enumerate(ranked) if c.name == suite.reference), None)
    lines = [
        "## Weight selection",
        "",
        "Rule (clients/eval/selection.py): highest mean success, then fewest collisions, then "
        "highest SPL.",
        "",
        f"Chosen: **{best.name}** (w1 collision, w2 goal, w3 likelihood, w4 exploration). The "
        f"paper's choice, {suite.reference}, ranks {place} of {len(ranked)} here.",
        "",
        "| Rank | Weights | Succ.(%) | Coll. | SPL |",
        "|---|---|---|---|---|",
    ]
    for i, c in enumerate(ranked[:10]):
        a = aggs[c.name]
        lines.append(
            f"| {i + 1} | {c.name} | {a['success'][0]:.1f} | {a['collisions'][0]:.2f} "
            f"| {a['spl'][0]:.3f} |"
        )
    lines.append("")
    return lines


def write_report(
    suite: Suite,
    results: Sequence[dict[str, Any]],
    episodes: Sequence[Episode],
    out_dir: Path,
    split: str,
    seeds: Sequence[int],
    elapsed_s: float | None = None,
    command: str | None = None,
) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault(r["method"], []).append(r)
    names = [c.name for c in suite.configs if groups.get(c.name)]
    aggs = {n: aggregate(groups[n]) for n in names}
    plots: list[str] = []
    if names:
        for metric, label in (("success", "success (%)"), ("collisions", "collisions / episode"),
                              ("spl", "SPL")):  # fmt: skip
            p = out_dir / f"{suite.name}-{metric}.png"
            paper = [suite.paper.get(n, {}).get(metric, (None, None))[0] for n in names]
            bar_chart(p, names, [aggs[n][metric] for n in names], paper, label, suite.name)
            plots.append(str(p))
    if suite.name == "ksweep" and names:
        ks = [c.k for c in suite.configs if c.name in aggs]
        p = out_dir / "ksweep.png"
        ksweep_plot(p, ks, [aggs[n]["success"] for n in names],
                    [aggs[n]["plan_ms"][0] for n in names], PAPER_KSWEEP_SUCCESS)  # fmt: skip
        plots.append(str(p))
    text = render(suite, results, episodes, split, seeds, elapsed_s, command, plots)
    path = out_dir / "report.md"
    path.write_text(text)
    return path
