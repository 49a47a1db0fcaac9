"""compose.yaml and the Dockerfiles hang together (no Docker engine is needed to check that)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_compose_names_the_four_services_and_existing_dockerfiles() -> None:
    yaml = pytest.importorskip("yaml", reason="PyYAML parses compose.yaml")
    spec = yaml.safe_load((ROOT / "compose.yaml").read_text())
    services = spec["services"]
    assert set(services) == {"redis", "planner", "inference", "simworker"}
    for name in ("planner", "inference", "simworker"):
        dockerfile = ROOT / services[name]["build"]["dockerfile"]
        assert dockerfile.is_file(), dockerfile
        text = dockerfile.read_text()
        # pyproject.toml names README.md as the readme: a build without it fails.
        assert "README.md" in text, f"{dockerfile.name} must copy README.md"
    assert services["planner"]["environment"]["FORESIGHT_EXECUTOR"] == "redis"
    gpu = services["inference"]["deploy"]["resources"]["reservations"]["devices"][0]
    assert gpu["capabilities"] == ["gpu"]


@pytest.mark.skipif(shutil.which("docker-compose") is None, reason="docker-compose not installed")
def test_docker_compose_validates_the_file() -> None:
    out = subprocess.run(
        ["docker-compose", "-f", str(ROOT / "compose.yaml"), "config", "-q"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
