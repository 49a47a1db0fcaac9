"""The planner's own errors, and the one place that maps every error to an HTTP answer."""

from __future__ import annotations

import logging

from services.common.contracts import BackendUnavailable
from services.common.http.errors import ApiError, FieldError
from services.planner.executors.base import ExecutorUnavailable
from services.planner.remote import RemoteRequestError

log = logging.getLogger("foresight.planner")

RETRY_AFTER_S = 1


class PlanError(ValueError):
    """A request the planner cannot serve, with the field at fault (answered with 422)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field
        self.message = message


class DeadlinePassed(RuntimeError):
    """The plan's deadline passed before planning could start (it waited too long)."""


def to_api_error(exc: Exception, episode_id: str) -> tuple[ApiError, str]:
    """The answer a plan's exception gets, and its kind for the error metric.

    User errors are 4xx, outages 503 with Retry-After, the inference service refusing our
    request 502, anything else 500 (logged here, with the episode).
    """
    retry = {"Retry-After": str(RETRY_AFTER_S)}
    if isinstance(exc, PlanError):
        loc: list[str | int] = ["body", *exc.field.split(".")]
        fields = [FieldError(loc=loc, msg=exc.message, type="value_error")]
        return ApiError(422, f"1 invalid field: body.{exc.field}", errors=fields), "invalid"
    if isinstance(exc, DeadlinePassed):
        return ApiError(503, str(exc), type="deadline_passed", headers=retry), "deadline_passed"
    if isinstance(exc, RemoteRequestError):
        log.error("a backend refused a request: %s", exc)
        detail = f"{exc.backend} refused the planner's request ({exc.status}): {exc.detail}"
        return ApiError(502, detail), "inference_refused"
    if isinstance(exc, ExecutorUnavailable | BackendUnavailable):
        return ApiError(503, str(exc), headers=retry), type(exc).__name__
    log.error("plan failed for episode %s", episode_id, exc_info=exc)
    return ApiError(500, "internal planner error", type="internal_error"), "internal"
