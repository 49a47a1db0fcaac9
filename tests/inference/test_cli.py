from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from services.cli.main import main


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["inference", "--proposer", "gpt9"], "unknown proposer backend 'gpt9'"),
        (["inference", "--detector", "yolo"], "unknown detector backend 'yolo'"),
        (["inference", "--proposer", "transformers", "--llava-path", "/nope"], "needs a model"),
        (["finetune-detr", "--detr-path", "/nope", "--out", "/tmp/x"], "is not a folder"),
        (["bench", "inference", "--repeats", "0"], "--repeats"),
    ],
)
def test_user_errors_exit_2_with_a_message(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    assert needle in capsys.readouterr().err


@pytest.mark.inference
def test_build_tiny_models_and_bench_json(
    tmp_path: Path, tiny_models: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["build-tiny-models", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "tiny-llava" / "config.json").exists()
    assert (tmp_path / "tiny-detr" / "model.safetensors").exists()
    capsys.readouterr()
    argv = ["bench", "inference", "--json", "--repeats", "1", "--image-size", "32"]
    argv += ["--llava-path", str(tiny_models.llava), "--detr-path", str(tiny_models.detr)]
    assert main(argv) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    result = json.loads(last)
    for key in ("propose_heuristic_k10_ms", "propose_tiny_k10_ms", "detect_tiny_ms"):
        assert result[key] > 0
    assert {f"propose_tiny_k{k}_ms" for k in (1, 10, 20)} <= set(result)
