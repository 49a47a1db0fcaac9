"""The planner's FastAPI app: wiring and lifespan. Routes are in routes.py, errors in errors.py.

Middleware, outermost first: admission (stamps each request's arrival, sheds plans over the
in-flight limit with 503), bearer auth (when tokens are configured), body limits (bytes and
read time). Then /plan waits for one of `plan_concurrency` planning slots, or gets 503 as
soon as a slot could no longer come in time for its deadline. Every error body has the one
shape of services/common/http/errors.py.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import TYPE_CHECKING, Any

from fastapi import FastAPI

from services.common.contracts import Detector, Proposer
from services.common.http.admission import AdmissionMiddleware, DeadlineSlots, InflightLimit
from services.common.http.auth import OPEN_PATHS, BearerAuthMiddleware
from services.common.http.body_limit import BodyLimitMiddleware
from services.common.http.errors import install_error_handlers
from services.common.schemas.plan import SERVICE_VERSION
from services.common.settings import EMBEDDED_PROPOSERS, Settings
from services.planner.core import Planner
from services.planner.deps import PlannerState
from services.planner.executors.base import RolloutExecutor
from services.planner.executors.factory import build_executor
from services.planner.metrics import PlannerMetrics
from services.planner.routes import router
from services.policies.embedded import embedded_proposer
from services.policies.heuristic import HeuristicProposer
from services.sim.layouts import ALL_SCENES
from services.sim.simulate import prewarm

if TYPE_CHECKING:
    from services.planner.viewer import ViewerHub

DESCRIPTION = """\
Counterfactual-simulation planning for embodied agents: send the agent's observation and goal
to `POST /plan` at every step and take the returned `action`. The planner keeps no state:
send the response's `belief` back as `memory`, and append your step to `history`.

Every error has one body shape, `ErrorBody`: `type` (a stable code), `detail` (a sentence),
`errors` (the fields at fault, 422 only). With auth on, every route but `/healthz` needs
`Authorization: Bearer <token>`.
"""


def build_planner(settings: Settings, executor: RolloutExecutor) -> Planner:
    proposer: Proposer = (
        embedded_proposer(settings.proposer)
        if settings.proposer in EMBEDDED_PROPOSERS
        else HeuristicProposer()
    )
    detector: Detector | None = None
    fallback: Proposer | None = None
    if settings.proposer == "http" or settings.detector == "http":
        from services.planner.remote import HttpDetector, HttpProposer, InferenceClient

        client = InferenceClient(
            settings.inference_url,
            timeout_s=settings.inference_timeout_s,
            token=settings.inference_token,
        )
        if settings.proposer == "http":
            proposer = HttpProposer(client)
            fallback = HeuristicProposer() if settings.inference_fallback else None
        if settings.detector == "http":
            detector = HttpDetector(client)
    if settings.proposer == "openai":
        from services.planner.openai_compat import OpenAIProposer

        proposer = OpenAIProposer.from_settings(settings)
        fallback = HeuristicProposer() if settings.inference_fallback else None
    return Planner(
        proposer=proposer,
        executor=executor,
        detector=detector,
        fallback_proposer=fallback,
        stream=settings.stream_proposals,
        overlap_perception=settings.overlap_perception,
    )


def create_app(
    settings: Settings | None = None, executor: RolloutExecutor | None = None
) -> FastAPI:
    settings = settings or Settings()
    limit = InflightLimit(max_inflight=settings.max_inflight_plans)
    viewer: ViewerHub | None = None

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        ex = executor or build_executor(settings)
        planner: Planner | None = None
        try:
            if settings.prewarm_scenes:  # the planner checks positions against the layouts
                await asyncio.to_thread(prewarm)
            warm = getattr(ex, "warm_up", None)
            if warm is not None:
                await warm()
            planner = build_planner(settings, ex)
            planner.observer = viewer
            slots = DeadlineSlots(settings.plan_concurrency)
            metrics = PlannerMetrics()
            metrics.track(limit, slots)
            app.state.foresight = PlannerState(
                settings=settings, planner=planner, executor=ex, metrics=metrics, slots=slots
            )
            yield
        finally:
            if viewer is not None:
                viewer.close()
            await _close_remotes(planner)
            if executor is None:
                await ex.aclose()

    app = FastAPI(
        title="Foresight planner",
        version=SERVICE_VERSION,
        description=DESCRIPTION,
        lifespan=lifespan,
    )
    install_error_handlers(app)
    app.include_router(router)
    open_paths = OPEN_PATHS
    if settings.ui:
        from services.planner.viewer import VIEWER_PATHS, install_viewer

        viewer = install_viewer(app, settings)
        open_paths |= VIEWER_PATHS  # the viewer checks a session cookie or the bearer itself
    # add_middleware wraps: the last added is the outermost.
    app.add_middleware(
        BodyLimitMiddleware,
        max_bytes=settings.max_body_bytes,
        read_timeout_s=settings.body_read_timeout_s,
    )
    app.add_middleware(BearerAuthMiddleware, tokens=settings.tokens(), open_paths=open_paths)
    app.add_middleware(AdmissionMiddleware, limited_paths=frozenset({"/plan"}), limit=limit)
    _document_scenes(app)
    return app


async def _close_remotes(planner: Planner | None) -> None:
    if planner is None:
        return
    seen: set[int] = set()
    for remote in (planner.proposer, planner.detector):
        client = getattr(remote, "client", None)
        close = getattr(client, "aclose", None)
        if close is not None and id(client) not in seen:
            seen.add(id(client))
            await close()


def _document_scenes(app: FastAPI) -> None:
    """The scene names the planner can simulate, as an enum in the OpenAPI schema.

    They are the embedded simulator's, which services.common's schemas do not import.
    """
    base = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = base()
            scene = schema.get("components", {}).get("schemas", {}).get("SceneRef")
            if scene is not None:
                scene["properties"]["name"]["enum"] = list(ALL_SCENES)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
