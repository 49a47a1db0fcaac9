"""HTTP routes of the inference service (thin: validation by the schemas, work by backends)."""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator

from fastapi import APIRouter, Request, Response
from fastapi.responses import StreamingResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from services.common.contracts import BackendUnavailable
from services.common.http.cancellation import ClientGone, unless_disconnected
from services.common.http.errors import PROMETHEUS_TEXT, ApiError, responses
from services.common.schemas.inference import (
    DetectRequest,
    DetectResponse,
    ProposeErrorEvent,
    ProposeRequest,
    ProposeResponse,
)
from services.inference.deps import BackendsDep, DetectorDep, ProposerDep, StateDep
from services.inference.images import BadInput
from services.policies.streaming import StreamEvent, stream_proposals

log = logging.getLogger(__name__)
router = APIRouter()


@router.get("/healthz")
async def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get(
    "/readyz",
    responses={503: {"description": "models still loading, or loading failed (`error`)"}},
)
async def readyz(state: StateDep, response: Response) -> dict[str, object]:
    if not state.ready:
        response.status_code = 503
        return {"ready": False, "error": state.load_error}
    return {"ready": True, "models": state.loaded_models}


@router.get("/metrics", summary="Prometheus metrics", **PROMETHEUS_TEXT)
async def metrics(state: StateDep) -> Response:
    return Response(generate_latest(state.metrics.registry), media_type=CONTENT_TYPE_LATEST)


@router.get("/v1/models")
async def models(backends: BackendsDep) -> dict[str, object]:
    return {
        "proposers": sorted(backends.proposers),
        "detectors": sorted(backends.detectors),
        "default_proposer": backends.default_proposer,
        "default_detector": backends.default_detector,
        "models": backends.models,
    }


def _fail(state: StateDep, route: str, backend: str, exc: Exception) -> ApiError:
    """Map a backend exception to an HTTP error (user errors 422, outages 503, bugs 500)."""
    if isinstance(exc, BadInput):
        status, detail = 422, str(exc)
    elif isinstance(exc, BackendUnavailable):
        status, detail = 503, f"{backend} backend unavailable: {exc}"
    else:
        log.exception("%s failed on backend %s", route, backend)
        status, detail = 500, f"internal error in the {backend} backend"
    state.metrics.requests.labels(route, backend, str(status)).inc()
    return ApiError(status, detail)


@router.post("/v1/propose", responses=responses(400, 401, 403, 408, 413, 422, 499, 500, 503))
async def propose(
    request: ProposeRequest, proposer: ProposerDep, state: StateDep, http: Request
) -> ProposeResponse:
    start = time.perf_counter()
    try:
        result = await unless_disconnected(proposer.propose(request), http)
    except ClientGone:
        state.metrics.requests.labels("propose", proposer.name, "499").inc()
        raise ApiError(499, "the client disconnected; the work was cancelled") from None
    except Exception as exc:
        raise _fail(state, "propose", proposer.name, exc) from None
    if len(result.sequences) != request.k or any(
        len(s.actions) != request.h for s in result.sequences
    ):
        log.error(
            "proposer %s broke its contract (k=%d, h=%d)", proposer.name, request.k, request.h
        )
        raise _fail(state, "propose", proposer.name, RuntimeError("wrong shape"))
    m = state.metrics
    m.latency.labels("propose", proposer.name).observe(time.perf_counter() - start)
    m.requests.labels("propose", proposer.name, "200").inc()
    m.sequences.labels(proposer.name).inc(len(result.sequences))
    return result


@router.post(
    "/v1/propose/stream",
    responses={
        200: {
            "content": {"application/x-ndjson": {}},
            "description": "one JSON object per line: an `action` event (ProposeActionEvent) "
            "as each action of each sequence is decoded, then `done` (ProposeDoneEvent) with "
            "the whole answer; `error` (ProposeErrorEvent) if it fails after it started",
        },
        **responses(400, 401, 403, 408, 413, 422, 500, 503),
    },
    response_class=StreamingResponse,
)
async def propose_stream(
    request: ProposeRequest, proposer: ProposerDep, state: StateDep
) -> StreamingResponse:
    """/v1/propose, streamed: simulation can start while the model is still decoding."""
    start = time.perf_counter()
    events = stream_proposals(proposer, request)
    try:
        first = await anext(events)
    except Exception as exc:
        raise _fail(state, "propose_stream", proposer.name, exc) from None

    async def body() -> AsyncIterator[bytes]:
        event: StreamEvent | None = first
        try:
            while event is not None:
                yield event.model_dump_json().encode() + b"\n"
                event = await anext(events, None)
        except Exception as exc:
            err = _fail(state, "propose_stream", proposer.name, exc)
            yield ProposeErrorEvent(error=err.type, detail=err.detail).model_dump_json().encode()
            return
        finally:
            await events.aclose()
        m = state.metrics
        m.latency.labels("propose_stream", proposer.name).observe(time.perf_counter() - start)
        m.requests.labels("propose_stream", proposer.name, "200").inc()

    return StreamingResponse(body(), media_type="application/x-ndjson")


@router.post("/v1/detect", responses=responses(400, 401, 403, 408, 413, 422, 500, 503))
async def detect(request: DetectRequest, detector: DetectorDep, state: StateDep) -> DetectResponse:
    start = time.perf_counter()
    try:
        result = await detector.detect(request)
    except Exception as exc:
        raise _fail(state, "detect", detector.name, exc) from None
    m = state.metrics
    m.latency.labels("detect", detector.name).observe(time.perf_counter() - start)
    m.requests.labels("detect", detector.name, "200").inc()
    m.detections.labels(detector.name).inc(len(result.detections))
    return result
