"""Prometheus metrics of the planner, on a registry owned by the app (no module globals)."""

from __future__ import annotations

from dataclasses import dataclass, field

from prometheus_client import CollectorRegistry, Counter, Histogram

_BUCKETS_MS = (1, 2, 3, 5, 8, 12, 20, 35, 50, 100, 200, 500, 1000, 2000, 5000)


@dataclass
class PlannerMetrics:
    registry: CollectorRegistry = field(default_factory=CollectorRegistry)

    def __post_init__(self) -> None:
        self.requests = Counter(
            "foresight_plan_requests",
            "POST /plan requests",
            ["method", "status"],
            registry=self.registry,
        )
        self.stage_ms = Histogram(
            "foresight_plan_stage_ms",
            "time per planning stage (ms)",
            ["stage"],
            buckets=_BUCKETS_MS,
            registry=self.registry,
        )
        self.degraded = Counter(
            "foresight_plan_degraded",
            "degraded responses by flag",
            ["flag"],
            registry=self.registry,
        )
        self.errors = Counter(
            "foresight_plan_errors", "errors by kind", ["kind"], registry=self.registry
        )
