"""Names and defaults written once: the registries, the CLI and the settings agree."""

from __future__ import annotations

from typing import get_args

from services.common.schemas.plan import Weights
from services.common.settings import (
    DETECTOR_BACKENDS,
    PROPOSER_BACKENDS,
    Settings,
)
from services.rollout_queue.keys import QueueKeys
from services.simworker.backends import BACKENDS
from services.simworker.options import WorkerOptions


def test_backend_names_are_the_settings_literals() -> None:
    fields = Settings.model_fields
    assert get_args(fields["proposer_backend"].annotation) == PROPOSER_BACKENDS
    assert get_args(fields["detector_backend"].annotation) == DETECTOR_BACKENDS
    assert set(get_args(fields["worker_backend"].annotation)) == set(BACKENDS)


def test_the_queue_defaults_are_the_settings_defaults() -> None:
    s = Settings()
    assert QueueKeys() == QueueKeys(pool=s.redis_pool, prefix=s.redis_prefix)
    assert WorkerOptions().prefix == s.redis_prefix


def test_the_default_weights_are_the_papers() -> None:
    w = Weights()
    assert (w.collision, w.goal, w.likelihood, w.exploration) == (1.5, 1.0, 0.3, 0.1)


def test_the_wire_fixture_types_are_the_layouts_fixture_types() -> None:
    # services/common cannot import the simulator, so the list is written out there; every
    # fixture of every scene must be sendable back as memory (a BelievedObject of its type).
    from services.common.categories import FIXTURE_TYPES
    from services.sim.layouts import ALL_ITHOR_SCENES
    from services.sim.scenes import load_layout

    used = {b.object_type for name in ALL_ITHOR_SCENES for b in load_layout(name).fixtures}
    assert used <= set(FIXTURE_TYPES), sorted(used - set(FIXTURE_TYPES))
