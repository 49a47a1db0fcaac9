"""The planning core: one observation and goal in, the next action out. No I/O of its own.

    perceive -> belief -> method (propose, simulate, score) -> PlanResponse

The same Planner runs inside the HTTP service, in-process in the evaluation harness, and in
tests; what it talks to (proposer, detector, rollout executor) is handed to it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from services.common.schemas.base import BelievedObject, Detection
from services.common.schemas.inference import DetectRequest
from services.common.schemas.plan import Method, PlanRequest, PlanResponse, Timing
from services.planner.belief import build_belief, detections_to_objects, merge
from services.planner.deadline import PERCEIVE_SHARE, before, now_ms
from services.planner.executors.base import RolloutExecutor
from services.planner.methods.base import PlanningMethod, StepContext
from services.planner.methods.registry import build_methods
from services.planner.scoring import visited_cells
from services.policies.heuristic import HeuristicProposer
from services.policies.oracle import OracleDetector
from services.policies.protocols import BackendUnavailable, Detector, Proposer
from services.sim.layouts import ALL_SCENES
from services.sim.scenes import load_scene


class PlanError(ValueError):
    """A request the planner cannot serve, with the field at fault (answered with 422)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field
        self.message = message


@dataclass
class Planner:
    proposer: Proposer
    executor: RolloutExecutor
    detector: Detector | None = None  # None: the oracle on the embedded scene
    fallback_proposer: Proposer | None = None
    oracle: OracleDetector | None = None

    def __post_init__(self) -> None:
        self.methods: dict[Method, PlanningMethod] = build_methods()
        if self.oracle is None:
            self.oracle = OracleDetector()

    async def plan(self, request: PlanRequest) -> PlanResponse:
        t0 = time.perf_counter()
        start_ms = now_ms()
        if request.scene.name not in ALL_SCENES:
            raise PlanError(
                "scene.name",
                f"unknown scene {request.scene.name!r}; valid: {', '.join(ALL_SCENES)}",
            )
        degraded: list[str] = []
        seen, perceive_degraded = await self._perceive(request, start_ms)
        degraded += perceive_degraded
        objects = merge(request.memory, seen, request.state, request.observation.fov_deg)
        belief = build_belief(request, objects)
        t1 = time.perf_counter()
        deadline = start_ms + request.deadline_ms
        visited = visited_cells([(h.position.x, h.position.z) for h in request.history[-50:]])
        ctx = StepContext(request, belief, self.proposer, self.executor, deadline, visited)
        method = self.methods[request.method]
        try:
            decision = await method.choose(ctx)
        except BackendUnavailable:
            if self.fallback_proposer is None:
                raise
            ctx.proposer = self.fallback_proposer
            decision = await method.choose(ctx)
            degraded.append("proposer_fallback")
        degraded += [d for d in decision.degraded if d not in degraded]
        chosen = decision.candidates[decision.chosen]
        total = (time.perf_counter() - t0) * 1000
        return PlanResponse(
            action=chosen.actions[0],
            sequence=chosen.actions,
            score=chosen.score,
            candidates=decision.candidates,
            chosen=decision.chosen,
            belief=objects,
            timing=Timing(
                perceive_ms=(t1 - t0) * 1000,
                propose_ms=decision.propose_ms,
                simulate_ms=decision.simulate_ms,
                score_ms=decision.score_ms,
                total_ms=total,
            ),
            degraded=degraded,
            method=request.method,
            rollouts=decision.rollouts,
        )

    async def _perceive(
        self, request: PlanRequest, start_ms: float
    ) -> tuple[list[BelievedObject], list[str]]:
        obs = request.observation
        if obs.detections is not None:
            return detections_to_objects(obs.detections), []
        if obs.image_b64 is not None and self.detector is not None:
            due = start_ms + PERCEIVE_SHARE * request.deadline_ms
            try:
                detect = self.detector.detect(
                    DetectRequest(
                        image_b64=obs.image_b64,
                        depth_b64=obs.depth_b64,
                        fov_deg=obs.fov_deg,
                        pose=request.state,
                        scene=request.scene,
                        seed=request.seed,
                    )
                )
                resp = await (detect if self.detector.local else before(detect, due, "detector"))
                return detections_to_objects(resp.detections), []
            except BackendUnavailable:
                return self._oracle(request), ["detector_fallback"]
        return self._oracle(request), []

    def _oracle(self, request: PlanRequest) -> list[BelievedObject]:
        assert self.oracle is not None
        scene = load_scene(request.scene.name, request.scene.placement_seed)
        dets: list[Detection] = self.oracle.observe(
            scene, request.state, request.seed, request.observation.fov_deg
        )
        return detections_to_objects(dets)


def embedded_planner(executor: RolloutExecutor) -> Planner:
    """The embedded defaults: heuristic proposer, oracle detector."""
    return Planner(proposer=HeuristicProposer(), executor=executor)
