"""`foresight demo`: start the planner on loopback, drive one episode over HTTP, draw it."""

from __future__ import annotations

import sys
from pathlib import Path

import httpx

from clients.agent.client import PlannerClient, PlannerError
from clients.agent.loop import StepLog, run_episode
from services.common.background import BackgroundServer, free_port
from services.common.schemas.plan import Method
from services.common.settings import Settings
from services.planner.app import create_app
from services.sim.scenes import load_scene
from services.sim.topdown import save_png


def run_demo(out: str, *, scene: str, seed: int, method: str, port: int = 0) -> int:
    try:
        m = Method(method)
        layout_scene = load_scene(scene, 0)
    except (ValueError, KeyError) as exc:
        print(f"foresight demo: {exc}", file=sys.stderr)
        return 2
    target = layout_scene.objects[seed % len(layout_scene.objects)].object_type
    settings = Settings(port=port or free_port(), local_workers=2)
    print(f"demo: {scene}, find the {target}, method {m.value}, seed {seed}")

    def show(s: StepLog) -> None:
        flag = "" if s.success else "  (blocked)"
        print(
            f"  step {s.step:3d}  {s.action:<13} {s.latency_ms:7.1f} ms  "
            f"{s.distance_m:5.2f} m to go{flag}"
        )

    app = create_app(settings)
    with BackgroundServer(app, settings.port) as srv, PlannerClient(srv.url) as client:
        try:
            run = run_episode(
                client.plan,
                scene=scene,
                placement_seed=0,
                target_type=target,
                method=m,
                seed=seed,
                on_step=show,
                episode_id=f"demo-{scene}",
            )
        except (PlannerError, httpx.HTTPError) as exc:
            print(f"foresight demo: a step was not answered: {exc}", file=sys.stderr)
            return 1
    Path(out).mkdir(parents=True, exist_ok=True)
    picture = Path(out) / "demo.png"
    cands, scores = [], []
    if run.last_response is not None:
        for c in run.last_response.candidates:
            if c.outcome is not None:
                scores.append(c.score or 0.0)
                cands.append([run.path[-2], (c.outcome.final_pose[0], c.outcome.final_pose[1])])
    last = run.path[-1]
    goal = min(
        (o for o in layout_scene.objects if o.object_type == target),
        key=lambda o: (o.x - last[0]) ** 2 + (o.z - last[1]) ** 2,
    )
    save_png(
        picture,
        layout_scene,
        path=run.path,
        candidates=cands or None,
        scores=scores or None,
        goal=(goal.x, goal.z),
        agent=(last[0], last[1], 0.0),
    )
    lat = sorted(s.latency_ms for s in run.log)
    median = lat[len(lat) // 2] if lat else 0.0
    print(
        f"{'success' if run.success else 'not reached'} after {run.steps} steps, "
        f"{run.collisions} collisions, median step latency {median:.1f} ms"
    )
    print(f"picture: {picture}")
    return 0
