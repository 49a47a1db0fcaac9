"""foresight-thor's process: images over the pipe, no process left by stop(), exit on EOF."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import tempfile

import numpy as np
import pytest

from tests.thor.conftest import NO_AI2THOR

pytest.importorskip("ai2thor.controller", reason=NO_AI2THOR)

from services.sim.backends.thor_backend import bridge_executable
from services.sim.thor_bridge.protocol import read_fields
from tests.thor.conftest import thor_controller

pytestmark = pytest.mark.thor


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.skipif(
    importlib.util.find_spec("services.sim.frames") is None,
    reason="services/sim/frames.py (the renderer's event images) has not landed yet",
)
def test_frame_and_depth_decode_into_ai2thor_shapes() -> None:
    c = thor_controller(scene="FloorPlan1", width=128, height=96, renderDepthImage=True)
    try:
        event = c.step("RotateRight")
        assert event.frame is not None and event.frame.shape == (96, 128, 3)
        assert event.frame.dtype == np.uint8 and event.frame.std() > 0
        assert event.depth_frame is not None and event.depth_frame.shape == (96, 128)
        assert event.depth_frame.dtype == np.float32
        assert 0.0 < float(np.median(event.depth_frame)) < 20.0  # metres
    finally:
        c.stop()


def test_headless_sends_no_images(controller: object) -> None:
    event = controller.step("Pass")  # type: ignore[attr-defined]
    assert event.frame is None and event.depth_frame is None


def test_stop_leaves_no_process() -> None:
    c = thor_controller(scene="FloorPlan1", headless=True)
    proc = c.server.unity_proc
    assert proc is not None and proc.poll() is None
    c.stop()
    assert proc.returncode is not None
    assert _gone(proc.pid)


def test_exits_cleanly_when_the_pipes_close() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        server, client = os.path.join(tmp, "server.pipe"), os.path.join(tmp, "client.pipe")
        os.mkfifo(server)
        os.mkfifo(client)
        env = {
            **os.environ,
            "AI2THOR_FIFO_SERVER_PIPE_PATH": server,
            "AI2THOR_FIFO_CLIENT_PIPE_PATH": client,
            "AI2THOR_SERVER_TYPE": "FIFO",
        }
        proc = subprocess.Popen([bridge_executable(), "-batchmode", "-nographics"], env=env)
        try:
            with open(server, "rb") as inp:
                kinds = [k for k, _ in read_fields(inp)]
                assert kinds == [1]  # the first message: metadata only
                with open(client, "wb"):
                    pass  # opened and closed without a word: end of the session
                assert proc.wait(timeout=20) == 0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
