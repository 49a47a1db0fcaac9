"""The planner's FastAPI app: POST /plan, /healthz, /readyz, /metrics; OpenAPI at /docs."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from services.common.schemas.plan import SERVICE_VERSION, PlanRequest, PlanResponse
from services.common.settings import Settings
from services.planner.core import PlanError, Planner
from services.planner.executors.base import ExecutorUnavailable, RolloutExecutor
from services.planner.executors.factory import build_executor
from services.planner.metrics import PlannerMetrics
from services.planner.remote import RemoteRequestError
from services.policies.heuristic import HeuristicProposer
from services.policies.protocols import BackendUnavailable, Detector, Proposer

log = logging.getLogger("foresight.planner")


@dataclass
class PlannerState:
    settings: Settings
    planner: Planner
    executor: RolloutExecutor
    metrics: PlannerMetrics


def get_state(request: Request) -> PlannerState:
    state: PlannerState = request.app.state.foresight
    return state


StateDep = Annotated[PlannerState, Depends(get_state)]


def build_planner(settings: Settings, executor: RolloutExecutor) -> Planner:
    proposer: Proposer = HeuristicProposer()
    detector: Detector | None = None
    fallback: Proposer | None = None
    if settings.proposer == "http" or settings.detector == "http":
        from services.planner.remote import HttpDetector, HttpProposer

        if settings.proposer == "http":
            proposer = HttpProposer(settings.inference_url, timeout_s=settings.inference_timeout_s)
            fallback = HeuristicProposer() if settings.inference_fallback else None
        if settings.detector == "http":
            detector = HttpDetector(settings.inference_url, timeout_s=settings.inference_timeout_s)
    return Planner(
        proposer=proposer, executor=executor, detector=detector, fallback_proposer=fallback
    )


def create_app(
    settings: Settings | None = None, executor: RolloutExecutor | None = None
) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        ex = executor or build_executor(settings)
        planner: Planner | None = None
        try:
            warm = getattr(ex, "warm_up", None)
            if warm is not None:
                await warm()
            planner = build_planner(settings, ex)
            app.state.foresight = PlannerState(
                settings=settings, planner=planner, executor=ex, metrics=PlannerMetrics()
            )
            yield
        finally:
            for remote in (planner.proposer, planner.detector) if planner else ():
                close = getattr(remote, "aclose", None)
                if close is not None:
                    await close()
            if executor is None:
                await ex.aclose()

    app = FastAPI(title="Foresight planner", version=SERVICE_VERSION, lifespan=lifespan)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, exc: RequestValidationError) -> JSONResponse:
        # Echoing the input back could itself be unencodable (NaN), so name fields only.
        errors = [
            {"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")), "type": e.get("type")}
            for e in exc.errors()
        ]
        return JSONResponse(status_code=422, content={"detail": errors})

    @app.middleware("http")
    async def limit_body(request: Request, call_next: Any) -> Response:
        length = request.headers.get("content-length")
        if length is not None and int(length) > settings.max_body_bytes:
            return JSONResponse(
                status_code=413,
                content={
                    "detail": f"request body of {length} bytes exceeds the limit of "
                    f"{settings.max_body_bytes} bytes (images must be under ~3 MiB)"
                },
            )
        response: Response = await call_next(request)
        return response

    @app.post("/plan", response_model=PlanResponse)
    async def plan(body: PlanRequest, st: StateDep) -> PlanResponse | JSONResponse:
        m = st.metrics
        try:
            resp = await st.planner.plan(body)
        except PlanError as exc:
            m.requests.labels(body.method.value, "422").inc()
            return JSONResponse(
                status_code=422,
                content={"detail": [{"loc": ["body", *exc.field.split(".")], "msg": exc.message}]},
            )
        except RemoteRequestError as exc:
            # The inference service refused what the planner sent: our bug, not the user's.
            log.error("inference service refused a request: %s", exc)
            m.requests.labels(body.method.value, "502").inc()
            m.errors.labels("inference_refused").inc()
            return JSONResponse(
                status_code=502, content={"detail": f"the inference service refused: {exc}"}
            )
        except (ExecutorUnavailable, BackendUnavailable) as exc:
            m.requests.labels(body.method.value, "503").inc()
            m.errors.labels(type(exc).__name__).inc()
            return JSONResponse(status_code=503, content={"detail": str(exc)})
        except Exception:
            log.exception("plan failed for episode %s", body.episode_id)
            m.requests.labels(body.method.value, "500").inc()
            m.errors.labels("internal").inc()
            return JSONResponse(status_code=500, content={"detail": "internal planner error"})
        m.requests.labels(body.method.value, "200").inc()
        t = resp.timing
        for stage, ms in (
            ("perceive", t.perceive_ms),
            ("propose", t.propose_ms),
            ("simulate", t.simulate_ms),
            ("score", t.score_ms),
            ("total", t.total_ms),
        ):
            m.stage_ms.labels(stage).observe(ms)
        for flag in resp.degraded:
            m.degraded.labels(flag).inc()
        return resp

    @app.get("/healthz")
    async def healthz() -> dict[str, str]:
        return {"status": "ok", "version": SERVICE_VERSION}

    @app.get("/readyz")
    async def readyz(st: StateDep) -> JSONResponse:
        try:
            status = await st.executor.status()
        except Exception as exc:  # the executor's own failure is the readiness answer
            return JSONResponse(status_code=503, content={"ready": False, "detail": str(exc)})
        code = 200 if status.get("ready") else 503
        return JSONResponse(status_code=code, content=status)

    @app.get("/metrics")
    async def metrics(st: StateDep) -> Response:
        return Response(generate_latest(st.metrics.registry), media_type=CONTENT_TYPE_LATEST)

    return app
