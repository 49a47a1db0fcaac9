"""Batch rollouts: K action sequences of horizon H from one state, all at once.

The loop runs over the H steps; every step is one vectorised `dynamics.step` over the K
candidates. No rendering happens here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from services.sim.dynamics import UNIFORMS_PER_STEP, BatchState, Statics, step

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def rng_for(seed: int, index: int) -> np.random.Generator:
    """The random stream of candidate `index` under plan seed `seed`.

    The batch path and the single-agent world both draw from this, two uniforms per step.
    """
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def candidate_uniforms(seed: int, indices: IntArray | list[int], horizon: int) -> FloatArray:
    """(K, H, 2) uniforms: row k is what rng_for(seed, indices[k]) yields over H steps."""
    return np.stack(
        [rng_for(seed, int(i)).random((horizon, UNIFORMS_PER_STEP)) for i in indices]
    ).reshape(len(indices), horizon, UNIFORMS_PER_STEP)


@dataclass(frozen=True)
class RolloutBatch:
    poses: FloatArray  # (K, H+1, 4): x, z, heading, horizon
    success: BoolArray  # (K, H)
    blocker: IntArray  # (K, H), index into Statics.boxes or -1
    severity: FloatArray  # (K, H)
    grasped: BoolArray  # (K, H)
    grasp_failed: BoolArray  # (K, H)
    dropped: IntArray  # (K, H) object index or -1
    held: IntArray  # (K, H+1) object held after each step (-1 none)

    @property
    def k(self) -> int:
        return int(self.poses.shape[0])

    @property
    def horizon(self) -> int:
        return int(self.poses.shape[1] - 1)


def rollout_batch(
    statics: Statics,
    start: BatchState,
    actions: IntArray,
    uniforms: FloatArray,
    *,
    targets: IntArray | None = None,
) -> RolloutBatch:
    """Simulate actions (K, H) from `start` (one agent, tiled to K) with per-candidate uniforms.

    targets: (K,) object index that PickupObject aims at (the believed goal), -1 for none.
    """
    k, h = actions.shape
    state = start.tile(k) if start.k == 1 else start.copy()
    tgt = np.full(k, -1, dtype=np.int64) if targets is None else targets
    poses = np.empty((k, h + 1, 4))
    held = np.empty((k, h + 1), dtype=np.int64)
    success = np.empty((k, h), dtype=bool)
    blocker = np.empty((k, h), dtype=np.int64)
    severity = np.empty((k, h))
    grasped = np.empty((k, h), dtype=bool)
    grasp_failed = np.empty((k, h), dtype=bool)
    dropped = np.empty((k, h), dtype=np.int64)
    poses[:, 0, :2] = state.xz
    poses[:, 0, 2] = state.heading
    poses[:, 0, 3] = state.horizon
    held[:, 0] = state.held
    for t in range(h):
        state, res = step(statics, state, actions[:, t], uniforms[:, t], targets=tgt)
        poses[:, t + 1, :2] = state.xz
        poses[:, t + 1, 2] = state.heading
        poses[:, t + 1, 3] = state.horizon
        held[:, t + 1] = state.held
        success[:, t] = res.success
        blocker[:, t] = res.blocker
        severity[:, t] = res.severity
        grasped[:, t] = res.grasped
        grasp_failed[:, t] = res.grasp_failed
        dropped[:, t] = res.dropped
    return RolloutBatch(poses, success, blocker, severity, grasped, grasp_failed, dropped, held)
