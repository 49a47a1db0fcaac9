"""Orchestration: run a suite over episodes x seeds in local processes, resumably.

Each finished episode is appended at once as one JSON line to DIR/results.jsonl; a rerun reads
that file and skips every (method, episode, seed) key already in it. Then the report, plots and
statistics are written from the whole file.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from clients.eval.runner import EpisodeResult, MethodConfig, load_episodes, run_episode
from clients.eval.suites import Suite, get_suite, shrink
from services.sim.episodes import Episode

DEFAULT_SEEDS = (42, 123, 256)
QUICK_EPISODES = 4
RESULTS = "results.jsonl"


@dataclass
class RunSummary:
    out_dir: Path
    results: list[dict[str, Any]]
    computed: int  # episodes run this time (0 on a fully resumed rerun)
    skipped: int
    elapsed_s: float
    report_path: Path | None


def repair_tail(path: Path) -> bool:
    """Cut a last line left unfinished by an interrupted run (no newline at the end), so that
    the next result starts a line of its own; True when something was cut."""
    if not path.exists() or path.stat().st_size == 0:
        return False
    with path.open("rb+") as fh:
        data = fh.read()
        if data.endswith(b"\n"):
            return False
        fh.truncate(data.rfind(b"\n") + 1)
    return True


def read_results(path: Path) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    if not path.exists():
        return out
    with path.open() as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a line cut short by an interrupted run: it is recomputed
    return out


def _key(d: dict[str, Any]) -> tuple[str, str, int]:
    return (d["method"], d["episode_id"], int(d["seed"]))


def _work(cfg: dict[str, Any], ep: dict[str, Any], seed: int, url: str | None) -> dict[str, Any]:
    from clients.eval.runner import get_planner

    config = MethodConfig(**cfg)
    result = run_episode(config, Episode.from_dict(ep), seed, get_planner(url, config.proposer))
    return result.to_dict()


def run_tasks(
    configs: Sequence[MethodConfig],
    episodes: Sequence[Episode],
    seeds: Sequence[int],
    out_dir: str | Path,
    workers: int = 2,
    planner_url: str | None = None,
    progress: bool = True,
) -> tuple[list[dict[str, Any]], int, int]:
    """Run every (config, episode, seed) not already in DIR/results.jsonl; return all results."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS
    if repair_tail(path):
        print(f"note: {path} ended in a line cut short; it is run again", file=sys.stderr)
    done = {_key(d) for d in read_results(path)}
    tasks = [
        (c, e, s)
        for s in seeds
        for e in episodes
        for c in configs
        if (c.name, e.episode_id, int(s)) not in done
    ]
    skipped = len(configs) * len(episodes) * len(seeds) - len(tasks)
    bar = tqdm(total=len(tasks), desc="eval", unit="ep", file=sys.stderr, disable=not progress)
    with path.open("a") as fh:

        def record(d: dict[str, Any]) -> None:
            fh.write(json.dumps(d, sort_keys=True) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            bar.update(1)

        if workers <= 1:
            for c, e, s in tasks:
                record(_work(c.to_dict(), e.to_dict(), int(s), planner_url))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                pending: set[Future[dict[str, Any]]] = {
                    pool.submit(_work, c.to_dict(), e.to_dict(), int(s), planner_url)
                    for c, e, s in tasks
                }
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in finished:
                        record(f.result())
    bar.close()
    wanted = {(c.name, e.episode_id, int(s)) for c in configs for e in episodes for s in seeds}
    results = [d for d in read_results(path) if _key(d) in wanted]
    # one line per key (a duplicate from an interrupted write keeps the first)
    seen: set[tuple[str, str, int]] = set()
    unique = []
    for d in results:
        if _key(d) not in seen:
            seen.add(_key(d))
            unique.append(d)
    return unique, len(tasks), skipped


def run_suite(
    suite: str | Suite,
    split: str | None = None,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    out_dir: str | Path = "eval-out",
    quick: bool = False,
    workers: int = 2,
    episodes: int | None = None,
    planner_url: str | None = None,
    episodes_path: str | Path | None = None,
    cap_k: int | None = None,
    cap_h: int | None = None,
    progress: bool = True,
    write_report: bool = True,
    command: str | None = None,
) -> RunSummary:
    t0 = time.perf_counter()
    s = get_suite(suite) if isinstance(suite, str) else suite
    if cap_k is not None or cap_h is not None:
        s = shrink(s, cap_k or 10**6, cap_h or 10**6)
    split = split or s.default_split
    if quick:
        seeds = tuple(seeds)[:1]
        episodes = episodes or QUICK_EPISODES
    eps = load_episodes(split, limit=episodes, path=episodes_path)
    check_manifest(Path(out_dir), s)
    results, computed, skipped = run_tasks(
        s.configs, eps, seeds, out_dir, workers=workers, planner_url=planner_url, progress=progress
    )
    elapsed = time.perf_counter() - t0
    report_path = None
    if write_report:
        from clients.eval.report import write_report as _write

        report_path = _write(
            s, results, eps, Path(out_dir), split=split, seeds=list(seeds),
            elapsed_s=elapsed, command=command,
        )  # fmt: skip
    return RunSummary(Path(out_dir), results, computed, skipped, elapsed, report_path)


class ManifestMismatch(ValueError):
    """DIR already holds results of differently configured methods under the same names."""


def check_manifest(out_dir: Path, suite: Suite) -> None:
    """Resumption is keyed by (method name, episode, seed): refuse to mix two configurations.

    DIR/run.json records every method's K, H, weights and temperature; a later run into the
    same DIR must agree for the methods they share, or it would skip work it never did.
    """
    configs = {c.name: _config_fingerprint(c) for c in suite.configs}
    path = out_dir / "run.json"
    if path.exists():
        recorded: dict[str, Any] = json.loads(path.read_text())
        clash = [n for n, fp in configs.items() if n in recorded and recorded[n] != fp]
        if clash:
            raise ManifestMismatch(
                f"{out_dir} holds results of {', '.join(clash)} run with other settings "
                f"(K, H or weights); use another --out"
            )
        configs = {**recorded, **configs}
    out_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(configs, indent=1, sort_keys=True))


def _config_fingerprint(c: MethodConfig) -> dict[str, Any]:
    fp = dataclasses.asdict(c)
    fp.pop("name", None)
    return fp


def by_method(results: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        out.setdefault(r["method"], []).append(r)
    return out


__all__ = ["EpisodeResult", "RunSummary", "by_method", "read_results", "run_suite", "run_tasks"]
