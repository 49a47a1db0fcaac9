"""DETR detector through transformers: DetrForObjectDetection + its image processor."""

from __future__ import annotations

import asyncio
import threading
import time
from pathlib import Path
from typing import Any

import torch
from transformers import AutoImageProcessor, DetrForObjectDetection

from services.common.categories import object_type
from services.common.schemas.inference import DetectRequest, DetectResponse
from services.inference.backends.transformers_llava import resolve_device
from services.inference.detection import camera_intrinsics, postprocess, to_detections
from services.inference.images import BadInput, decode_depth, decode_image


class DetrDetector:
    name = "detr"
    local = True

    def __init__(self, path: str, device: str = "auto") -> None:
        if not Path(path).is_dir():
            raise FileNotFoundError(f"detr_path {path!r} is not a directory")
        self.model_name = Path(path).name
        self.device = resolve_device(device)
        self.processor: Any = AutoImageProcessor.from_pretrained(path)  # type: ignore[no-untyped-call]
        model: Any = DetrForObjectDetection.from_pretrained(path)
        self.model: Any = model.to(self.device).eval()
        # Labels must be the 15 categories (objectType or paper names); fail at start-up if not.
        self.id2label = {
            int(i): object_type(str(name)) for i, name in self.model.config.id2label.items()
        }
        self._lock = threading.Lock()

    def detect_sync(self, request: DetectRequest) -> DetectResponse:
        start = time.perf_counter()
        image = decode_image(request.image_b64)
        size = (image.height, image.width)
        depth = None
        if request.depth_b64 is not None:
            if request.pose is None:
                raise BadInput("depth_b64 needs pose to place detections in the world frame")
            depth = decode_depth(request.depth_b64, size)
        inputs = self.processor(images=image, return_tensors="pt")
        with self._lock, torch.inference_mode():
            out = self.model(pixel_values=inputs["pixel_values"].to(self.device))
        raw = postprocess(
            out.logits[0].cpu(), out.pred_boxes[0].cpu(), size, request.score_threshold
        )
        intr = camera_intrinsics(image.width, image.height, request.fov_deg, request.intrinsics)
        detections = to_detections(raw, self.id2label, depth, intr, request.pose)
        return DetectResponse(
            detections=detections,
            backend=self.name,
            model=self.model_name,
            elapsed_ms=(time.perf_counter() - start) * 1000.0,
        )

    async def detect(self, request: DetectRequest) -> DetectResponse:
        return await asyncio.to_thread(self.detect_sync, request)
