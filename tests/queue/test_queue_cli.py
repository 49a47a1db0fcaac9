"""`foresight worker` and `foresight bench queue`: parsing and exit code 2 on user errors."""

from __future__ import annotations

import argparse

import pytest

from services.cli import worker_cmd


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="foresight")
    sub = parser.add_subparsers(dest="command")
    worker_cmd.add_parser(sub)
    bench = sub.add_parser("bench").add_subparsers(dest="bench")
    worker_cmd.add_bench(bench)
    return parser


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--concurrency", "0"], "worker_concurrency"),
        (["--backend", "nope"], "worker_backend"),
        (["--redis", "http://127.0.0.1:6379"], "redis_url"),
        (["--backend-opt", "sleep_ms"], "KEY=VALUE"),
        (["--backend-opt", "colour=red"], "unknown option"),
        (["--backend-opt", "sleep_ms=-5"], "negative"),
        (["--janitor-min-idle-ms", "0"], "positive"),
    ],
)
def test_worker_user_errors_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = _parser().parse_args(["worker", *argv])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err


def test_bench_queue_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    args = _parser().parse_args(["bench", "queue", "--json", "--plans", "400"])
    assert args.json is True and args.plans == 400 and args.workers == 2 and args.k == 10
    bad = _parser().parse_args(["bench", "queue", "--plans", "3"])
    assert bad.func(bad) == 2
    assert "--plans" in capsys.readouterr().err


def test_bench_without_redis_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    args = _parser().parse_args(["bench", "queue", "--redis", "redis://127.0.0.1:1/0"])
    assert args.func(args) == 2
    assert "unreachable" in capsys.readouterr().err
