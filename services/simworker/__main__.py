"""`python -m services.simworker --redis URL ...`: one worker process (see options.py)."""

from __future__ import annotations

import argparse
import sys

from services.simworker.entry import run_from_args
from services.simworker.options import add_worker_arguments


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.simworker")
    add_worker_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
