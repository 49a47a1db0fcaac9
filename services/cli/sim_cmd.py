"""`foresight bench sim`."""

from __future__ import annotations

import argparse
from typing import Any


def add_bench(bench: Any) -> None:
    b = bench.add_parser("sim", help="simulator: batch rollouts, facade steps, rendering")
    b.add_argument("--json", action="store_true", help="one JSON object on the last line")
    b.add_argument("--quick", action="store_true")
    b.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from loadtest.sim_bench import run_sim_bench

    return run_sim_bench(as_json=args.json, quick=args.quick)
