"""`foresight episodes`: build the 200-episode evaluation set, write it, and print its statistics.

The statistics table prints the paper's numbers beside ours, because the set is generated from
procedural rooms and can only come close to the paper's set, not equal it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from services.sim.episodes import PAPER_STATS, build_episodes, episode_stats, write_jsonl

_ROWS = (
    ("optimal_actions", "optimal length (actions)"),
    ("obstacles", "obstacles near route"),
    ("target_distance_m", "target distance (m)"),
)


def add_parser(subparsers: Any) -> None:
    """Register `episodes` on the `foresight` command's subparsers."""
    parser = subparsers.add_parser(
        "episodes",
        help="build the evaluation episode set and print its statistics",
        description="Build the 200 evaluation episodes (50 validation, 150 test), write them "
        "as JSON lines and print their statistics beside the paper's.",
    )
    parser.add_argument("--out", required=True, help="JSONL file to write")
    parser.add_argument("--seed", type=int, default=0, help="episode-set seed (default 0)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build, write, report; exit code 2 for a bad argument or an unwritable --out."""
    out = Path(args.out)
    if out.is_dir() or not out.parent.is_dir():
        print(
            f"foresight episodes: cannot write {args.out!r}: no such file location", file=sys.stderr
        )
        return 2
    t0 = time.perf_counter()
    try:
        episodes = build_episodes(int(args.seed))
        write_jsonl(args.out, episodes)
    except OSError as e:
        print(f"foresight episodes: cannot write {args.out!r}: {e.strerror or e}", file=sys.stderr)
        return 2
    except ValueError as e:
        print(f"foresight episodes: {e}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - t0
    print(format_stats(episode_stats(episodes)))
    print(f"\nwrote {len(episodes)} episodes to {args.out} in {elapsed:.1f} s")
    return 0


def format_stats(stats: dict[str, Any]) -> str:
    """A plain-text table: ours beside the paper's, then the counts."""
    lines = [f"{'statistic':<28} {'ours':>16} {'paper':>16}"]
    for key, label in _ROWS:
        ours = stats[key]
        pm, ps = PAPER_STATS[key]
        lines.append(
            f"{label:<28} {ours['mean']:>8.1f} ± {ours['std']:<5.1f} {pm:>8.1f} ± {ps:<5.1f}"
        )
    geo = stats["geodesic_m"]
    lines.append(f"{'geodesic distance (m)':<28} {geo['mean']:>8.1f} ± {geo['std']:<5.1f}")
    for title, key in (
        ("split", "splits"),
        ("room type", "room_types"),
        ("category", "categories"),
    ):
        lines.append("")
        lines.append(f"episodes per {title}:")
        for name, n in sorted(stats[key].items()):
            lines.append(f"  {name:<26} {n:>4}")
    return "\n".join(lines)
