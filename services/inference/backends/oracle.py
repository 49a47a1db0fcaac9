"""The embedded simulator's ground-truth detector behind /v1/detect (needs `scene` and `pose`)."""

from __future__ import annotations

import time

from services.common.schemas.inference import DetectRequest, DetectResponse
from services.inference.images import BadInput
from services.policies.oracle import OracleDetector


class OracleOverHttp:
    name = "oracle"
    local = True
    model_name = "embedded-ground-truth"

    def __init__(self, noise: bool = True) -> None:
        self.oracle = OracleDetector(noise=noise)

    def detect_sync(self, request: DetectRequest) -> DetectResponse:
        from services.sim.scenes import load_scene

        start = time.perf_counter()
        if request.scene is None or request.pose is None:
            raise BadInput("the oracle detector needs `scene` and `pose` in the request")
        try:
            scene = load_scene(request.scene.name, request.scene.placement_seed)
        except ValueError as exc:
            raise BadInput(str(exc)) from None
        found = self.oracle.observe(scene, request.pose, request.seed)
        kept = [d for d in found if d.score >= request.score_threshold]
        return DetectResponse(
            detections=kept,
            backend=self.name,
            model=self.model_name,
            elapsed_ms=(time.perf_counter() - start) * 1000.0,
        )

    async def detect(self, request: DetectRequest) -> DetectResponse:
        return self.detect_sync(request)
