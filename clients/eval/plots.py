"""K-sweep plot and per-method bar charts (PNG, matplotlib Agg)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def bar_chart(
    path: str | Path,
    names: Sequence[str],
    ours: Sequence[tuple[float, float]],
    paper: Sequence[float | None],
    ylabel: str,
    title: str,
) -> Path:
    """Ours (mean, std across seeds) as bars with error bars, the paper's value as a marker."""
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(names)), 3.6))
    xs = list(range(len(names)))
    means = [0.0 if math.isnan(m) else m for m, _ in ours]
    stds = [0.0 if math.isnan(s) else s for _, s in ours]
    ax.bar(xs, means, yerr=stds, capsize=3, color="#4c78a8", label="ours")
    px = [x for x, p in zip(xs, paper, strict=True) if p is not None and not math.isnan(p)]
    py = [p for p in paper if p is not None and not math.isnan(p)]
    if px:
        ax.scatter(px, py, color="#e45756", marker="D", zorder=3, label="paper")
    ax.set_xticks(xs)
    ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def ksweep_plot(
    path: str | Path,
    ks: Sequence[int],
    success: Sequence[tuple[float, float]],
    ms_per_step: Sequence[float],
    paper_success: dict[int, float],
) -> Path:
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    ax.errorbar(
        ks, [m for m, _ in success], yerr=[0.0 if math.isnan(s) else s for _, s in success],
        marker="o", capsize=3, label="ours success (%)",
    )  # fmt: skip
    pk = sorted(paper_success)
    ax.plot(pk, [paper_success[k] for k in pk], "D--", color="#e45756", label="paper success (%)")
    ax.set_xlabel("K (candidates)")
    ax.set_ylabel("success (%)")
    ax2 = ax.twinx()
    ax2.plot(ks, ms_per_step, "s:", color="gray", label="ours ms/step")
    ax2.set_ylabel("planning ms/step")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=8, loc="lower right")
    ax.set_title("K sweep")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
