"""Prometheus metrics of the inference service, on a registry owned by one app instance."""

from __future__ import annotations

from dataclasses import dataclass

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)


@dataclass(frozen=True, slots=True)
class InferenceMetrics:
    registry: CollectorRegistry
    requests: Counter
    latency: Histogram
    sequences: Counter
    detections: Counter
    ready: Gauge

    @classmethod
    def create(cls) -> InferenceMetrics:
        registry = CollectorRegistry()
        return cls(
            registry=registry,
            requests=Counter(
                "foresight_inference_requests",
                "Requests by route, backend and HTTP status",
                ["route", "backend", "status"],
                registry=registry,
            ),
            latency=Histogram(
                "foresight_inference_latency_seconds",
                "Backend time per request",
                ["route", "backend"],
                buckets=LATENCY_BUCKETS,
                registry=registry,
            ),
            sequences=Counter(
                "foresight_inference_sequences",
                "Action sequences proposed",
                ["backend"],
                registry=registry,
            ),
            detections=Counter(
                "foresight_inference_detections",
                "Detections returned",
                ["backend"],
                registry=registry,
            ),
            ready=Gauge(
                "foresight_inference_ready", "1 once every backend is loaded", registry=registry
            ),
        )
