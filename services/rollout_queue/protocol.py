"""What crosses Redis: msgpack of the pydantic wire models, validated on decode. Never pickle:
a worker must not run code because someone could write to its Redis."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Final, TypeVar

import msgpack
from pydantic import BaseModel, ValidationError

from services.common.schemas.rollout import Belief, RolloutJob, RolloutReply

VERSION: Final = b"1"
MAX_PAYLOAD_BYTES: Final = 4 * 1024 * 1024
JOB_FIELD: Final = b"job"
VERSION_FIELD: Final = b"v"

M = TypeVar("M", bound=BaseModel)


class ProtocolError(ValueError):
    """A payload that is not a valid message of this protocol version."""


def encode(model: BaseModel) -> bytes:
    # mode="json" turns enums and tuples into msgpack-native types; the decoder re-validates.
    packed: bytes = msgpack.packb(model.model_dump(mode="json"), use_bin_type=True)
    return packed


def decode(raw: bytes | None, model: type[M]) -> M:
    if raw is None:
        raise ProtocolError(f"missing {model.__name__} payload")
    if len(raw) > MAX_PAYLOAD_BYTES:
        raise ProtocolError(f"{model.__name__} payload of {len(raw)} bytes is too large")
    try:
        data = msgpack.unpackb(raw, raw=False, strict_map_key=True)
    except (ValueError, msgpack.ExtraData, msgpack.FormatError, msgpack.StackError) as e:
        raise ProtocolError(f"{model.__name__} payload is not msgpack: {e}") from e
    if not isinstance(data, dict):
        raise ProtocolError(f"{model.__name__} payload is {type(data).__name__}, not a map")
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise ProtocolError(f"invalid {model.__name__}: {e.error_count()} error(s): {e}") from e


def job_fields(job: RolloutJob) -> dict[bytes, bytes]:
    """The stream entry of one job."""
    return {VERSION_FIELD: VERSION, JOB_FIELD: encode(job)}


def job_from_fields(fields: Mapping[bytes, bytes]) -> RolloutJob:
    version = fields.get(VERSION_FIELD)
    if version != VERSION:
        raise ProtocolError(f"unsupported job protocol version {version!r}")
    return decode(fields.get(JOB_FIELD), RolloutJob)


def encode_belief(belief: Belief) -> bytes:
    return encode(belief)


def decode_belief(raw: bytes | None) -> Belief:
    return decode(raw, Belief)


def encode_reply(reply: RolloutReply) -> bytes:
    return encode(reply)


def decode_reply(raw: bytes | None) -> RolloutReply:
    return decode(raw, RolloutReply)
