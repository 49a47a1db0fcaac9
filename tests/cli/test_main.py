from __future__ import annotations

import subprocess
import sys

import pytest

from services.cli.main import build_parser, main

COMMANDS = {
    "serve",
    "planner",
    "demo",
    "episodes",
    "worker",
    "inference",
    "eval",
    "bench",
    "build-tiny-models",
    "finetune-detr",
}
BENCHES = {"sim", "plan", "queue", "inference"}


def test_every_command_group_is_registered() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) >= COMMANDS
    bench = sub.choices["bench"]
    bench_sub = next(a for a in bench._actions if a.dest == "bench")
    assert set(bench_sub.choices) >= BENCHES


def test_no_command_prints_help_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().err


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "services.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_bad_user_input_is_a_message_and_exit_2() -> None:
    out = _cli("demo", "--scene", "FloorPlan999")
    assert out.returncode == 2
    assert "FloorPlan999" in out.stderr and "Traceback" not in out.stderr


def test_serve_rejects_a_bad_redis_url() -> None:
    out = _cli("serve", "--queue", "http://nope")
    assert out.returncode == 2
    assert "redis_url" in out.stderr and "Traceback" not in out.stderr


def test_worker_rejects_bad_backend_options_cleanly() -> None:
    out = _cli(
        "worker",
        "--redis",
        "redis://127.0.0.1:1/0",
        "--backend",
        "ai2thor",
        "--backend-opt",
        "bogus=1",
    )
    assert out.returncode == 2
    assert "bogus" in out.stderr and "Traceback" not in out.stderr
