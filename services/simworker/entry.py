"""The worker process's entry, shared by `foresight worker` and `python -m services.simworker`."""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys

from services.simworker.backends import BackendError
from services.simworker.options import OptionError, from_args
from services.simworker.worker import run_worker


def run_from_args(args: argparse.Namespace) -> int:
    """Run one worker until SIGTERM/SIGINT; a user error is a message and exit code 2."""
    try:
        settings, options = from_args(args)
    except OptionError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    logging.basicConfig(level=settings.log_level, format="%(asctime)s %(name)s %(message)s")
    try:
        asyncio.run(run_worker(settings, options))
    except BackendError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
