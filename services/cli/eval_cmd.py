"""`foresight eval`: run an evaluation suite and write DIR/report.md and DIR/results.jsonl."""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any


def add_parser(subparsers: Any) -> None:
    """Register `eval` on the `foresight` command's subparsers."""
    from clients.eval.suites import SUITES

    p = subparsers.add_parser(
        "eval",
        help="run an evaluation suite (the paper's tables) and write a report",
        description="Run a suite over the evaluation episodes for each seed, in local processes "
        "or against a running planner; resumable (DIR/results.jsonl); writes DIR/report.md.",
    )
    p.add_argument("--suite", required=True, help=f"one of: {', '.join(SUITES)}")
    p.add_argument("--split", choices=("val", "test"), default=None,
                   help="episode split (default: test; val for grid and sensitivity)")  # fmt: skip
    p.add_argument("--seeds", default="42,123,256", help="comma-separated (default 42,123,256)")
    p.add_argument("--out", default="eval-out", help="output directory (default eval-out)")
    p.add_argument("--quick", action="store_true", help="4 episodes, one seed (< 2 minutes)")
    p.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    p.add_argument("--episodes", type=int, default=None, help="use only N episodes of the split")
    p.add_argument("--episodes-file", default=None, help="episodes JSONL (default: built, cached)")
    p.add_argument("--planner-url", default=None, help="run against a planner at URL (POST /plan)")
    p.set_defaults(func=run)


def _fail(msg: str) -> int:
    print(f"foresight eval: {msg}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from clients.agent.client import PlannerError
    from clients.eval.harness import run_suite
    from clients.eval.suites import SUITES

    if args.suite not in SUITES:
        return _fail(f"unknown suite {args.suite!r}; valid: {', '.join(SUITES)}")
    try:
        seeds = [int(s) for s in str(args.seeds).split(",") if s.strip()]
    except ValueError:
        return _fail(f"--seeds must be comma-separated integers, got {args.seeds!r}")
    if not seeds or any(s < 0 for s in seeds):
        return _fail("--seeds needs at least one non-negative integer")
    if args.workers < 1:
        return _fail("--workers must be at least 1")
    if args.episodes is not None and args.episodes < 1:
        return _fail("--episodes must be at least 1")
    url = args.planner_url
    if url is not None and not url.startswith(("http://", "https://")):
        return _fail(f"--planner-url must start with http:// or https://, got {url!r}")
    command = "foresight " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    try:
        summary = run_suite(
            args.suite,
            split=args.split,
            seeds=seeds,
            out_dir=args.out,
            quick=args.quick,
            workers=args.workers,
            episodes=args.episodes,
            planner_url=url,
            episodes_path=args.episodes_file,
            command=command,
        )
    except OSError as e:
        return _fail(f"cannot read or write {getattr(e, 'filename', '') or args.out}: "
                     f"{e.strerror or e}")  # fmt: skip
    except ValueError as e:
        return _fail(str(e))
    except Exception as e:  # a planner over HTTP that is down or answers an error
        if isinstance(e, PlannerError) or type(e).__module__.startswith("httpx"):
            return _fail(f"planner at {url}: {e}")
        raise
    print(
        f"{summary.computed} episodes run, {summary.skipped} resumed, "
        f"{summary.elapsed_s:.1f} s; report: {summary.report_path}"
    )
    return 0
