"""Payloads round-trip through msgpack and the wire schemas; anything else is rejected."""

from __future__ import annotations

import pickle

import msgpack
import pytest
from queue_helpers import make_belief, make_candidates

from services.common.schemas.rollout import RolloutJob, RolloutReply
from services.rollout_queue.protocol import (
    MAX_PAYLOAD_BYTES,
    ProtocolError,
    decode_belief,
    decode_reply,
    encode_belief,
    encode_reply,
    job_fields,
    job_from_fields,
)
from services.sim.simulate import RolloutSimulator


def test_job_round_trip() -> None:
    job = RolloutJob(
        request_id="r1", candidates=make_candidates(3), seed=42, deadline_unix_ms=1.5e12
    )
    assert job_from_fields(job_fields(job)) == job


def test_belief_and_reply_round_trip() -> None:
    belief = make_belief()
    assert decode_belief(encode_belief(belief)) == belief
    trajs = RolloutSimulator().simulate(belief, make_candidates(2), 7)
    reply = RolloutReply(request_id="r1", worker="h:1", trajectories=trajs, elapsed_ms=1.0)
    assert decode_reply(encode_reply(reply)) == reply


@pytest.mark.parametrize(
    "raw",
    [
        b"\xc1\xc1garbage",  # not msgpack
        msgpack.packb([1, 2, 3]),  # not a map
        msgpack.packb({"request_id": "r"}),  # fields missing
        msgpack.packb(
            {"request_id": "r", "candidates": [], "seed": 1, "deadline_unix_ms": 1.0}
        ),  # no candidates
        msgpack.packb(
            {
                "request_id": "r",
                "candidates": [{"index": 0, "actions": ["Fly"]}],
                "seed": 1,
                "deadline_unix_ms": 1.0,
            }
        ),  # unknown action
        pickle.dumps({"request_id": "r"}),  # pickle is never accepted
        msgpack.packb({"x": 1}) + b"trailing",
    ],
)
def test_garbage_jobs_are_rejected(raw: bytes) -> None:
    with pytest.raises(ProtocolError):
        job_from_fields({b"v": b"1", b"job": raw})


def test_wrong_version_missing_field_and_oversize_are_rejected() -> None:
    job = RolloutJob(request_id="r", candidates=make_candidates(1), seed=1, deadline_unix_ms=1.0)
    fields = job_fields(job)
    with pytest.raises(ProtocolError, match="version"):
        job_from_fields({**fields, b"v": b"999"})
    with pytest.raises(ProtocolError, match="missing"):
        job_from_fields({b"v": b"1"})
    with pytest.raises(ProtocolError, match="too large"):
        decode_belief(b"\x00" * (MAX_PAYLOAD_BYTES + 1))


def test_extra_fields_are_rejected() -> None:
    data = make_belief().model_dump(mode="json")
    data["surprise"] = 1
    with pytest.raises(ProtocolError, match="invalid Belief"):
        decode_belief(msgpack.packb(data))
