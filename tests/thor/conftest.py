"""ai2thor's own Controller against foresight-thor: the real client, no stand-in for it."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest

from services.sim.backends.thor_backend import bridge_executable

NO_AI2THOR = "ai2thor is not installed (the thor extra)"


def thor_controller(**kwargs: Any) -> Any:
    from ai2thor.controller import Controller

    # ai2thor 5.0.0 puts DISPLAY=None into an external build's environment without a display.
    display = {} if "DISPLAY" in os.environ else {"x_display": ":0"}
    return Controller(local_executable_path=bridge_executable(), **display, **kwargs)


@pytest.fixture(scope="module")
def controller() -> Iterator[Any]:
    c = thor_controller(scene="FloorPlan1", headless=True, gridSize=0.25, rotateStepDegrees=15)
    yield c
    c.stop()


@pytest.fixture
def fresh(controller: Any) -> Any:
    controller.reset("FloorPlan1")
    return controller
