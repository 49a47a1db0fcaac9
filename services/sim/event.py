"""The Event a Controller step returns, shaped like ai2thor's `ai2thor.server.Event`."""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

RenderFn = Callable[[], tuple[NDArray[np.uint8], NDArray[np.float32] | None, Any]]


class Event:
    """metadata is computed eagerly (it is cheap); images are rendered on first access."""

    def __init__(self, metadata: dict[str, Any], render: RenderFn | None) -> None:
        self.metadata = metadata
        self._render = render

    @cached_property
    def _images(self) -> tuple[NDArray[np.uint8] | None, NDArray[np.float32] | None, Any]:
        if self._render is None:
            return None, None, None
        return self._render()

    @property
    def frame(self) -> NDArray[np.uint8] | None:
        """(H, W, 3) uint8 RGB, or None when the controller was built with renderImage=False."""
        return self._images[0]

    @property
    def depth_frame(self) -> NDArray[np.float32] | None:
        """(H, W) float32 planar depth in metres, when renderDepthImage=True."""
        return self._images[1]

    @cached_property
    def instance_detections2D(self) -> dict[str, tuple[int, int, int, int]] | None:
        """objectId -> (x1, y1, x2, y2) pixel box, when renderInstanceSegmentation=True."""
        boxes = self._images[2]
        if boxes is None:
            return None
        return dict(boxes() if callable(boxes) else boxes)

    @property
    def cv2img(self) -> NDArray[np.uint8] | None:
        f = self.frame
        return None if f is None else f[:, :, ::-1]

    def __repr__(self) -> str:
        m = self.metadata
        return (
            f"<Event {m['lastAction']} success={m['lastActionSuccess']} "
            f"position={m['agent']['position']}>"
        )
