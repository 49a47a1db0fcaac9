"""`python -m services.simworker --redis URL ...`: one worker process (see options.py)."""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys

from services.simworker.backends import BackendError
from services.simworker.options import OptionError, add_worker_arguments, from_args
from services.simworker.worker import run_worker


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.simworker")
    add_worker_arguments(parser)
    args = parser.parse_args(argv)
    try:
        settings, options = from_args(args)
    except OptionError as e:
        parser.error(str(e))
    logging.basicConfig(level=settings.log_level, format="%(asctime)s %(name)s %(message)s")
    try:
        asyncio.run(run_worker(settings, options))
    except BackendError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
