"""Frames on the wire: RGB images as base64 PNG/JPEG, depth maps as base64 float32 .npy.

Both sides, once: the encoders serve every client that sends an observation (the agent,
benchmarks); the decoders check what arrives (the inference backends, the `looking`
proposer) and raise BadInput, which the services answer with 422.
"""

from __future__ import annotations

import base64
import binascii
import io

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError


def encode_image(img: Image.Image | NDArray[np.uint8], fmt: str = "PNG") -> str:
    if not isinstance(img, Image.Image):
        img = Image.fromarray(np.asarray(img, dtype=np.uint8))
    buf = io.BytesIO()
    img.save(buf, format=fmt)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def encode_depth(depth: NDArray[np.floating]) -> str:
    buf = io.BytesIO()
    np.save(buf, np.asarray(depth, dtype=np.float32), allow_pickle=False)
    return base64.b64encode(buf.getvalue()).decode("ascii")


MAX_PIXELS = 4096 * 4096


class BadInput(ValueError):
    """A request payload that cannot be decoded; the route answers 422 with this message.

    `field` names the payload at fault (image_b64, depth_b64) where one is.
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


def _b64(data: str, what: str) -> bytes:
    try:
        return base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        raise BadInput(f"{what} is not valid base64", what) from None


def decode_image(data: str) -> Image.Image:
    """An RGB PIL image from base64 PNG/JPEG bytes."""
    raw = _b64(data, "image_b64")
    try:
        with Image.open(io.BytesIO(raw)) as img:
            if img.width * img.height > MAX_PIXELS:
                raise BadInput(f"image is too large: {img.width}x{img.height}", "image_b64")
            return img.convert("RGB")
    except (UnidentifiedImageError, OSError, Image.DecompressionBombError) as exc:
        raise BadInput(f"image_b64 is not a readable image: {exc}", "image_b64") from None


def decode_depth(data: str, shape: tuple[int, int] | None) -> NDArray[np.float32]:
    """A HxW float32 depth map (metres) from base64 .npy bytes; must match the image's
    (H, W) `shape` when there is an image (None: no image to match)."""
    raw = _b64(data, "depth_b64")
    try:
        arr = np.load(io.BytesIO(raw), allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise BadInput(f"depth_b64 is not a .npy array: {exc}", "depth_b64") from None
    if arr.ndim != 2 or arr.dtype.kind not in "fiu":
        raise BadInput(
            f"depth must be a 2-D numeric array, got {arr.dtype} {arr.shape}", "depth_b64"
        )
    if shape is not None and tuple(arr.shape) != shape:
        raise BadInput(
            f"depth shape {tuple(arr.shape)} does not match the image {shape}", "depth_b64"
        )
    if arr.size > MAX_PIXELS:
        raise BadInput(f"depth is too large: {arr.shape}", "depth_b64")
    out: NDArray[np.float32] = arr.astype(np.float32, copy=False)
    return out
