"""`thor_bridge_steps_per_s`: MoveAhead/Rotate steps per second through ai2thor + foresight-thor.

Called by `foresight bench sim`. Both figures come from one run on the same machine, so their
ratio is meaningful; AI2-THOR's published Unity figures are 13-22 actions/s at 300x300.
"""

from __future__ import annotations

import os
import time
from typing import Any

from services.sim.backends.thor_backend import bridge_executable

_CYCLE = ("MoveAhead", "RotateRight", "MoveAhead", "RotateLeft")


def _rate(n: int, **kwargs: Any) -> float:
    from ai2thor.controller import Controller

    display = {} if "DISPLAY" in os.environ else {"x_display": ":0"}
    exe = bridge_executable()
    c = Controller(local_executable_path=exe, scene="FloorPlan1", **display, **kwargs)
    try:
        for action in _CYCLE:  # warm-up: first renders build the renderer
            c.step(action)
        t0 = time.perf_counter()
        for i in range(n):
            event = c.step(_CYCLE[i % len(_CYCLE)])
            if kwargs.get("headless") is False:
                assert event.frame is not None  # the frame really crossed the pipe
        return n / (time.perf_counter() - t0)
    finally:
        c.stop()


def thor_bridge_steps_per_s(n: int = 300) -> dict[str, float]:
    """Steps/s without rendering (headless) and with a 300x300 RGB frame on every step."""
    return {
        "no_render": _rate(n, headless=True),
        "frame_300x300": _rate(n, headless=False, width=300, height=300),
        "steps": float(n),
    }


if __name__ == "__main__":
    print(thor_bridge_steps_per_s())
