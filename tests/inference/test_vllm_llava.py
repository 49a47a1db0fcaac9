"""The vLLM backend's configuration helpers (vllm itself is not importable here)."""

from __future__ import annotations

import json
from pathlib import Path


def test_nested_awq_config_is_detected_for_vllm(tmp_path: Path) -> None:
    from services.inference.backends.vllm_llava import nested_quantization

    (tmp_path / "config.json").write_text(
        json.dumps({"text_config": {"quantization_config": {"quant_method": "awq"}}})
    )
    assert nested_quantization(str(tmp_path)) == "awq"
    (tmp_path / "config.json").write_text(
        json.dumps({"quantization_config": {"quant_method": "compressed-tensors"}})
    )
    assert nested_quantization(str(tmp_path)) is None  # vLLM detects top-level configs itself
