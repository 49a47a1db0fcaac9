"""ai2thor 5.0.0's FIFO framing (ai2thor/fifo_server.py), seen from the Unity side.

A message is a run of fields, each a 5-byte header (`!BI`: field type, body length) and a body,
ended by an END_OF_MESSAGE header with an empty body. Python sends one ACTION field (JSON);
Unity answers with one METADATA field (msgpack) and zero or more raw image fields.
"""

from __future__ import annotations

import json
import struct
from enum import IntEnum
from typing import Any, BinaryIO, Final

import msgpack

HEADER: Final = struct.Struct("!BI")


class FieldType(IntEnum):
    METADATA = 1
    ACTION = 2
    ACTION_RESULT = 3
    RGB_IMAGE = 4
    DEPTH_IMAGE = 5
    NORMALS_IMAGE = 6
    FLOWS_IMAGE = 7
    CLASSES_IMAGE = 8
    IDS_IMAGE = 9
    END_OF_MESSAGE = 255


class PipeClosed(Exception):
    """The other side closed its end: the normal way a session ends."""


def _read_exact(stream: BinaryIO, n: int) -> bytes:
    data = stream.read(n)
    if data is None or len(data) < n:
        raise PipeClosed
    return data


def read_fields(stream: BinaryIO) -> list[tuple[int, bytes]]:
    """One message's fields, up to (not including) END_OF_MESSAGE."""
    fields: list[tuple[int, bytes]] = []
    while True:
        kind, length = HEADER.unpack(_read_exact(stream, HEADER.size))
        if kind == FieldType.END_OF_MESSAGE:
            return fields
        fields.append((kind, _read_exact(stream, length) if length else b""))


def read_action(stream: BinaryIO) -> dict[str, Any]:
    """The next action dict; ValueError if the message carries none or it is not an object."""
    for kind, body in read_fields(stream):
        if kind == FieldType.ACTION:
            action = json.loads(body)
            if not isinstance(action, dict):
                raise ValueError(f"action must be a JSON object, got {type(action).__name__}")
            return action
    raise ValueError("message without an ACTION field")


def encode_message(metadata: dict[str, Any], images: list[tuple[FieldType, bytes]]) -> bytes:
    """A full reply: metadata first (ai2thor needs it to size the images), then images, EOM."""
    body = msgpack.packb(metadata, use_bin_type=True)
    parts = [HEADER.pack(FieldType.METADATA, len(body)), body]
    for kind, data in images:
        parts += [HEADER.pack(kind, len(data)), data]
    parts.append(HEADER.pack(FieldType.END_OF_MESSAGE, 0))
    return b"".join(parts)


def write_message(
    stream: BinaryIO, metadata: dict[str, Any], images: list[tuple[FieldType, bytes]]
) -> None:
    try:
        stream.write(encode_message(metadata, images))
        stream.flush()
    except BrokenPipeError:
        raise PipeClosed from None
