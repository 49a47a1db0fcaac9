"""Report sections on seed noise: mean ± SE across seeds, and the pairwise findings.

A difference between two rows is stated as a finding only when a paired test on the same
episodes supports it (clients/eval/stats.py `pairwise`); otherwise the report says that the
difference is within noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from clients.eval.metrics import seed_se
from clients.eval.stats import pairwise

SE_METRICS = (("success", "Succ.(%)", "{:.1f}"), ("collisions", "Coll.", "{:.2f}"),
              ("spl", "SPL", "{:.3f}"))  # fmt: skip
PAIR_METRICS = ("success", "collisions", "spl")
ALPHA = 0.05


def _pm(fmt: str, mean: float, se: float) -> str:
    if mean != mean:  # nan
        return "n/a"
    return fmt.format(mean) + (" ± n/a" if se != se else " ± " + fmt.format(se))


def seed_noise_lines(names: Sequence[str], groups: dict[str, list[dict[str, Any]]]) -> list[str]:
    lines = [
        "## Seed noise (mean ± standard error across seeds)",
        "",
        "For each seed the metric over its episodes; then the mean of the seeds' values and its "
        "standard error, std(ddof=1) / sqrt(seeds). With one seed the SE is not defined (n/a).",
        "",
        "| Method | seeds | " + " | ".join(label for _, label, _ in SE_METRICS) + " |",
        "|---|---|" + "---|" * len(SE_METRICS),
    ]
    for name in names:
        rows = groups.get(name) or []
        if not rows:
            continue
        seeds = len({int(r["seed"]) for r in rows})
        cells = [_pm(fmt, *seed_se(rows, m)) for m, _, fmt in SE_METRICS]
        lines.append(f"| {name} | {seeds} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def pairwise_lines(
    pairs: Sequence[tuple[str, str]], groups: dict[str, list[dict[str, Any]]]
) -> list[str]:
    present = [(a, b) for a, b in pairs if groups.get(a) and groups.get(b)]
    if not present:
        return []
    tests = pairwise(groups, present, PAIR_METRICS, ALPHA)
    lines = [
        "## Pairwise findings",
        "",
        "Test: a paired t-test (scipy.stats.ttest_rel) over the episodes both rows ran, on each "
        "episode's mean over the shared seeds (success as the fraction of seeds that succeeded); "
        f"p Bonferroni-corrected over all {len(tests)} tests here. We pair by episode rather "
        "than by (episode, seed), and do not use McNemar's test on the (episode, seed) pairs, "
        "because the seeds of one episode share its start and goal and are not independent: "
        "counting them as separate pairs would overstate the evidence. A difference is a "
        f"**finding** only when the adjusted p < {ALPHA}; otherwise it is within noise.",
        "",
        "| A | B | metric | episodes | A | B | B - A | t | p (adjusted) | |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in tests:
        scale = 100.0 if t.metric == "success" else 1.0
        fmt = "{:.1f}" if t.metric == "success" else "{:.3f}"
        verdict = "**finding**" if t.finding else "within noise"
        lines.append(
            f"| {t.a} | {t.b} | {t.metric} | {t.n} | {fmt.format(scale * t.mean_a)} | "
            f"{fmt.format(scale * t.mean_b)} | {fmt.format(scale * (t.mean_b - t.mean_a))} | "
            f"{t.t:.2f} | {t.p_adjusted:.3g} | {verdict} |"
        )
    return [*lines, ""]
