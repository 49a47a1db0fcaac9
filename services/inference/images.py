"""Decoding of the base64 payloads of /v1/propose and /v1/detect (user errors -> BadInput).

The codecs live in services/common/images.py (clients and the embedded proposers use them);
re-exported here for the backends.
"""

from __future__ import annotations

from services.common.images import (
    MAX_PIXELS,
    BadInput,
    decode_depth,
    decode_image,
    encode_depth,
    encode_image,
)

__all__ = ["MAX_PIXELS", "BadInput", "decode_depth", "decode_image", "encode_depth", "encode_image"]
