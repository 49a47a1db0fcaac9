"""Stopping child processes politely, then firmly."""

from __future__ import annotations

import signal
import subprocess
from collections.abc import Sequence
from typing import Any


def stop_all(procs: Sequence[subprocess.Popen[Any]], timeout_s: float = 10.0) -> None:
    """SIGTERM every process still running, wait up to `timeout_s` each, SIGKILL the rest."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
