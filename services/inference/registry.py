"""Build the configured backends from Settings (heavy imports happen here, lazily)."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from services.common.contracts import Detector, Proposer
from services.common.settings import (
    DETECTOR_BACKENDS,
    EMBEDDED_PROPOSERS,
    PROPOSER_BACKENDS,
    Settings,
)

log = logging.getLogger(__name__)


class BackendConfigError(ValueError):
    """A backend name or path that cannot work (a user error in the configuration)."""


@dataclass
class Backends:
    """The loaded backends by name; the first of each kind is the default."""

    proposers: dict[str, Proposer] = field(default_factory=dict)
    detectors: dict[str, Detector] = field(default_factory=dict)
    default_proposer: str = "heuristic"
    default_detector: str = "oracle"
    models: dict[str, str] = field(default_factory=dict)

    async def aclose(self) -> None:
        for backend in [*self.proposers.values(), *self.detectors.values()]:
            close = getattr(backend, "aclose", None)
            if close is not None:
                await close()


def _require(path: str | None, what: str) -> str:
    if not path:
        raise BackendConfigError(f"the {what} backend needs a model path (FORESIGHT_{what}_PATH)")
    return path


def build_proposer(name: str, settings: Settings) -> Proposer:
    if name in EMBEDDED_PROPOSERS:
        from services.policies.embedded import embedded_proposer

        return embedded_proposer(name)
    if name == "transformers":
        from services.inference.backends.transformers_llava import TransformersLlavaProposer

        return TransformersLlavaProposer(_require(settings.llava_path, "LLAVA"), settings.device)
    if name == "vllm":
        from services.inference.backends.vllm_llava import VllmLlavaProposer

        return VllmLlavaProposer(_require(settings.llava_path, "LLAVA"))
    raise BackendConfigError(
        f"unknown proposer backend {name!r}; valid: {', '.join(PROPOSER_BACKENDS)}"
    )


def build_detector(name: str, settings: Settings) -> Detector:
    if name == "oracle":
        from services.inference.backends.oracle import OracleOverHttp

        return OracleOverHttp()
    if name == "detr":
        from services.inference.backends.detr import DetrDetector

        return DetrDetector(_require(settings.detr_path, "DETR"), settings.device)
    raise BackendConfigError(
        f"unknown detector backend {name!r}; valid: {', '.join(DETECTOR_BACKENDS)}"
    )


def build_backends(settings: Settings) -> Backends:
    """The configured proposer and detector, plus the heuristic proposer as a cheap spare."""
    backends = Backends(
        default_proposer=settings.proposer_backend, default_detector=settings.detector_backend
    )
    backends.proposers[settings.proposer_backend] = build_proposer(
        settings.proposer_backend, settings
    )
    if "heuristic" not in backends.proposers:
        backends.proposers["heuristic"] = build_proposer("heuristic", settings)
    backends.detectors[settings.detector_backend] = build_detector(
        settings.detector_backend, settings
    )
    if settings.profile:
        _profiled(backends, settings.profile)
    for kind, table in (("proposer", backends.proposers), ("detector", backends.detectors)):
        for name, backend in table.items():
            backends.models[f"{kind}:{name}"] = str(getattr(backend, "model_name", name))
            log.info("loaded %s backend %s", kind, name)
    return backends


def _profiled(backends: Backends, profile_name: str) -> None:
    """Every backend paced by one simulated GPU under the profile (load tests only)."""
    from services.common.cost_profile import ProfileError, load_profile
    from services.inference.simulated_gpu import ProfiledDetector, ProfiledProposer, SimulatedGpu

    try:
        gpu = SimulatedGpu(load_profile(profile_name))
    except ProfileError as e:
        raise BackendConfigError(str(e)) from e
    log.warning("simulated stage costs: the %s profile paces every answer", profile_name)
    backends.proposers = {n: ProfiledProposer(p, gpu) for n, p in backends.proposers.items()}
    backends.detectors = {n: ProfiledDetector(d, gpu) for n, d in backends.detectors.items()}
