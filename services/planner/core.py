"""The planning core: one observation and goal in, the next action out. No I/O of its own.

    perceive -> belief -> method (propose, simulate, score) -> PlanResponse

The same Planner runs inside the HTTP service, in-process in the evaluation harness, and in
tests; what it talks to (proposer, detector, rollout executor) is handed to it.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass

from services.common.clock import now_ms
from services.common.contracts import BackendUnavailable, Detector, Proposer
from services.common.schemas.base import BelievedObject, Detection
from services.common.schemas.inference import DetectRequest
from services.common.schemas.plan import Method, PlanRequest, PlanResponse, Timing
from services.common.schemas.rollout import Belief
from services.planner.belief import (
    MAX_BELIEVED,
    build_belief,
    bumped_fixtures,
    detections_to_objects,
    fixture_entries,
    fixture_sightings,
    merge,
    split_memory,
)
from services.planner.deadline import PERCEIVE_SHARE, before
from services.planner.errors import DeadlinePassed, PlanError
from services.planner.executors.base import RolloutExecutor
from services.planner.methods.base import PlanningMethod, StepContext
from services.planner.methods.registry import build_methods
from services.planner.observer import PlanObserver
from services.planner.request_checks import check_request, in_scene
from services.planner.scoring import visited_cells
from services.planner.warnings import agent_warnings
from services.policies.embedded import embedded_proposer
from services.policies.oracle import OracleDetector
from services.policies.streaming import streams
from services.sim.scene import SceneLayout
from services.sim.scenes import load_scene

__all__ = ["PlanError", "Planner", "embedded_planner"]


@dataclass
class Planner:
    proposer: Proposer
    executor: RolloutExecutor
    detector: Detector | None = None  # None: the oracle on the embedded scene
    fallback_proposer: Proposer | None = None
    oracle: OracleDetector | None = None
    stream: bool = True  # a remote proposer's actions feed the rollouts as they are decoded
    overlap_perception: bool = True  # a remote detector runs beside the proposer
    observer: PlanObserver | None = None  # sees every plan (the viewer); None costs nothing

    def __post_init__(self) -> None:
        self.methods: dict[Method, PlanningMethod] = build_methods()
        if self.oracle is None:
            self.oracle = OracleDetector()

    async def plan(
        self, request: PlanRequest, *, arrived_unix_ms: float | None = None
    ) -> PlanResponse:
        """Plan one step. The deadline runs from `arrived_unix_ms` (when the request reached
        the service; default now), so time spent waiting to be served counts against it."""
        t0 = time.perf_counter()
        start_ms = now_ms()
        arrived = start_ms if arrived_unix_ms is None else min(arrived_unix_ms, start_ms)
        queue_ms = start_ms - arrived
        deadline = arrived + request.deadline_ms
        if start_ms >= deadline:
            raise DeadlinePassed(
                f"the plan waited {queue_ms:.1f} ms to be served, past its deadline of "
                f"{request.deadline_ms:g} ms"
            )
        layout = check_request(request)
        visited = visited_cells([(h.position.x, h.position.z) for h in request.history[-50:]])
        perception = _Perception(self, request, arrived, layout)
        if self.overlap_perception and perception.remote:
            # The detector's round trip runs beside the proposer's: the proposer is told
            # what the agent remembers, the rollouts get this step's detections too.
            believed = build_belief(request, perception.remembered, perception.fixtures)
            perceived: asyncio.Task[Belief] | None = asyncio.ensure_future(perception.belief())
        else:
            believed = await perception.belief()
            perceived = None
        watch = None if self.observer is None else self.observer.watch(self.executor)
        ctx = StepContext(
            request,
            believed,
            self.proposer,
            self.executor if watch is None else watch.executor,
            deadline,
            visited,
            perceived=perceived,
            # Only a proposer with a stream of its own gains from the streamed path.
            stream=self.stream and not self.proposer.local and streams(self.proposer),
        )
        method = self.methods[request.method]
        degraded: list[str] = []
        try:
            try:
                decision = await method.choose(ctx)
            except BackendUnavailable:
                if self.fallback_proposer is None:
                    raise
                ctx.proposer, ctx.stream = self.fallback_proposer, False
                decision = await method.choose(ctx)
                degraded.append("proposer_fallback")
            final = await ctx.simulation_belief()
        finally:
            if perceived is not None and not perceived.done():
                perceived.cancel()
        objects = [*fixture_entries(layout, perception.fixtures), *final.objects]
        degraded = perception.degraded + degraded
        degraded += [d for d in ctx.proposer_degraded + decision.degraded if d not in degraded]
        chosen = decision.candidates[decision.chosen]
        total = queue_ms + (time.perf_counter() - t0) * 1000
        response = PlanResponse(
            action=chosen.actions[0],
            sequence=chosen.actions,
            score=chosen.score,
            candidates=decision.candidates,
            chosen=decision.chosen,
            belief=objects,
            timing=Timing(
                queue_ms=queue_ms,
                perceive_ms=perception.ms,
                propose_ms=decision.propose_ms,
                simulate_ms=decision.simulate_ms,
                score_ms=decision.score_ms,
                total_ms=total,
            ),
            degraded=degraded,
            warnings=agent_warnings(request, decision.candidates),
            method=request.method,
            rollouts=decision.rollouts,
            proposals_dropped=ctx.proposals_dropped,
        )
        if watch is not None:
            watch.planned(request, response)
        return response

    async def _perceive(
        self, request: PlanRequest, arrived_ms: float, layout: SceneLayout
    ) -> tuple[list[BelievedObject], set[str], list[str]]:
        """This step's sightings: given, detected (remote or in-process), or the oracle's;
        the objects, and the ids of the fixtures seen.

        A sensor can place things wrongly (depth errors, the oracle's noise): what it puts
        outside the room is dropped, so the belief the client sends back as `memory` always
        passes the request checks.
        """
        dets, flags = await self._sightings(request, arrived_ms)
        if dets is None:
            seen, fixtures = self._oracle(request, layout)
        else:
            seen, fixtures = detections_to_objects(dets), fixture_sightings(layout, dets)
        return [o for o in seen if in_scene(layout, o.position)], fixtures, flags

    async def _sightings(
        self, request: PlanRequest, arrived_ms: float
    ) -> tuple[list[Detection] | None, list[str]]:
        """The detections given or detected; None: the oracle's (with why, if a fallback)."""
        obs = request.observation
        if obs.detections is not None:
            return list(obs.detections), []
        if obs.image_b64 is not None and self.detector is not None:
            due = arrived_ms + PERCEIVE_SHARE * request.deadline_ms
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
                return list(resp.detections), []
            except BackendUnavailable:
                return None, ["detector_fallback"]
        return None, []

    def _oracle(
        self, request: PlanRequest, layout: SceneLayout
    ) -> tuple[list[BelievedObject], set[str]]:
        assert self.oracle is not None
        scene = load_scene(request.scene.name, request.scene.placement_seed)
        fov = request.observation.fov_deg
        dets: list[Detection] = self.oracle.observe(scene, request.state, request.seed, fov)
        fixtures = self.oracle.observe_fixtures(layout, request.state, request.seed, fov)
        return detections_to_objects(dets), set(fixtures)


class _Perception:
    """One step's perception, run once, before or beside proposing."""

    def __init__(
        self, planner: Planner, request: PlanRequest, arrived_ms: float, layout: SceneLayout
    ) -> None:
        self.planner, self.request, self.arrived, self.layout = planner, request, arrived_ms, layout
        obs = request.observation
        detector = planner.detector
        self.remote = (
            obs.detections is None
            and obs.image_b64 is not None
            and detector is not None
            and not detector.local
        )
        self.degraded: list[str] = []
        self.ms = 0.0
        self.remembered, remembered_fixtures = split_memory(request.memory)
        # What the agent ran into is known too, seen or not: a failed move is a touch.
        self.fixtures = remembered_fixtures | bumped_fixtures(
            layout, request.history, request.state
        )

    async def belief(self) -> Belief:
        t0 = time.perf_counter()
        r = self.request
        seen, fixtures, self.degraded = await self.planner._perceive(r, self.arrived, self.layout)
        self.fixtures = self.fixtures | fixtures
        room = MAX_BELIEVED - len(self.fixtures)  # the response's belief is the next memory
        objects = merge(self.remembered, seen, r.state, r.observation.fov_deg)[:room]
        self.ms = (time.perf_counter() - t0) * 1000
        return build_belief(r, objects, self.fixtures)


def embedded_planner(executor: RolloutExecutor, proposer: str = "heuristic") -> Planner:
    """The embedded defaults: an embedded proposer (heuristic, or looking), oracle detector."""
    return Planner(proposer=embedded_proposer(proposer), executor=executor)
