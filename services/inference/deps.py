"""FastAPI dependencies: the app state and the backend a request asks for."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Query, Request

from services.common.contracts import Detector, Proposer
from services.common.http.errors import ApiError
from services.inference.registry import Backends
from services.inference.state import InferenceState


async def get_state(request: Request) -> InferenceState:
    state: InferenceState = request.app.state.inference
    return state


StateDep = Annotated[InferenceState, Depends(get_state)]


async def get_backends(state: StateDep) -> Backends:
    if state.backends is None:
        detail = "models are still loading" if state.load_error is None else state.load_error
        raise ApiError(503, detail, headers={"Retry-After": "5"})
    return state.backends


BackendsDep = Annotated[Backends, Depends(get_backends)]
BackendName = Annotated[
    str | None, Query(max_length=32, description="a loaded backend; default: the configured one")
]


async def get_proposer(backends: BackendsDep, backend: BackendName = None) -> Proposer:
    name = backend or backends.default_proposer
    if name not in backends.proposers:
        loaded = ", ".join(sorted(backends.proposers))
        raise ApiError(400, f"unknown or unloaded proposer backend; loaded: {loaded}")
    return backends.proposers[name]


async def get_detector(backends: BackendsDep, backend: BackendName = None) -> Detector:
    name = backend or backends.default_detector
    if name not in backends.detectors:
        loaded = ", ".join(sorted(backends.detectors))
        raise ApiError(400, f"unknown or unloaded detector backend; loaded: {loaded}")
    return backends.detectors[name]


ProposerDep = Annotated[Proposer, Depends(get_proposer)]
DetectorDep = Annotated[Detector, Depends(get_detector)]
