"""What the inference app holds between requests: settings, backends, metrics, readiness."""

from __future__ import annotations

from dataclasses import dataclass, field

from services.common.settings import Settings
from services.inference.metrics import InferenceMetrics
from services.inference.registry import Backends


@dataclass
class InferenceState:
    settings: Settings
    metrics: InferenceMetrics
    backends: Backends | None = None
    load_error: str | None = None
    loaded_models: dict[str, str] = field(default_factory=dict)

    @property
    def ready(self) -> bool:
        return self.backends is not None
