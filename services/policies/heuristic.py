"""The `heuristic` proposer: the embedded stand-in for the language model.

It behaves like an LLM planner prompted with the goal, the agent's pose, the believed objects
and the recent history — and nothing else:
- it knows where the goal is believed to be (once detected), never the walls or furniture;
- it emits a sequence one action at a time, imagining that every action succeeds
  (dead reckoning, as a model reasoning in text would);
- it reacts to feedback in the history (a MoveAhead that did not move the agent) by turning;
- without a believed goal it explores: mostly forward, with turns, avoiding recent places.
Each action is sampled from softmax(logits / T) cut to its top-p nucleus; the returned
log-likelihood is the sequence's log-probability under the untempered policy, as vLLM reports
raw log-probabilities by default.
"""

from __future__ import annotations

import time
from typing import Final

import numpy as np
from numpy.typing import NDArray

from services.common.actions import (
    ACTION_INDEX,
    ACTIONS,
    LOOK_STEP_DEG,
    MOVE_STEP_M,
    ROTATE_STEP_DEG,
    Action,
)
from services.common.schemas.inference import ProposedSequence, ProposeRequest, ProposeResponse
from services.policies.feedback import failed_moves
from services.policies.goal import choose_goal
from services.policies.sampling import log_softmax, nucleus_probs, sample_rows
from services.sim.physics import angle_diff_deg
from services.sim.scene import CAMERA_HEIGHT_M

MOVE: Final = ACTION_INDEX[Action.MOVE_AHEAD]
ROT_L: Final = ACTION_INDEX[Action.ROTATE_LEFT]
ROT_R: Final = ACTION_INDEX[Action.ROTATE_RIGHT]
LOOK_U: Final = ACTION_INDEX[Action.LOOK_UP]
LOOK_D: Final = ACTION_INDEX[Action.LOOK_DOWN]
PICK: Final = ACTION_INDEX[Action.PICKUP]
PUT: Final = ACTION_INDEX[Action.PUT]

# A language prior: moving forward is the most common next step in instruction data.
PRIOR: Final = np.array([1.0, 0.0, 0.0, -2.5, -2.5, -5.0, -6.0])
REACH_M: Final = 0.55
BUMP_MEMORY: Final = 12
VERSION: Final = "heuristic-1"


class HeuristicPolicy:
    """Pure function of the request: logits for the next action given an imagined pose."""

    def __init__(self, request: ProposeRequest) -> None:
        self.request = request
        goal_type = request.goal.object_type
        state = request.state
        sx, sz = state.position.x, state.position.z
        # The planner names the goal it scores against; alone, the same rule picks it.
        named = [o for o in request.objects if o.object_id == request.goal_object_id]
        best = named[0] if named else choose_goal(request.objects, goal_type, state)
        if best is not None:
            self.goal: tuple[float, float, float] | None = (
                best.position.x,
                best.position.y,
                best.position.z,
            )
        else:
            self.goal = None
        self.pickup = request.goal.type == "pickup" and state.held_object is None
        hist = request.history
        self.recent = np.array([[h.position.x, h.position.z] for h in hist[-16:]]).reshape(-1, 2)
        # History entries are (pose the action was taken from, action). A MoveAhead that left the
        # agent where it was reads, in the prompt, as "MoveAhead failed here": a model remembers
        # where and which way it bumped, and does not propose that move from there again.
        bumps = failed_moves(hist, state)[-BUMP_MEMORY:]
        self.bumps = np.array(bumps, dtype=np.float64).reshape(-1, 3)
        self.bumped = (
            bool(bumps)
            and bool(hist)
            and bumps[-1][:2]
            == (
                hist[-1].position.x,
                hist[-1].position.z,
            )
            and hist[-1].action is Action.MOVE_AHEAD
        )
        self.recent_bumps = sum(1 for b in bumps if np.hypot(b[0] - sx, b[1] - sz) < 0.6)
        # Failed moves from this very spot: the feedback "I keep bumping here". (Turning in
        # place is not being stuck.)
        self.stuck = sum(1 for b in bumps if np.hypot(b[0] - sx, b[1] - sz) < 0.05)
        # It also continues the turn it was making (plans read as "keep turning left").
        turns = [
            h.action for h in hist[-3:] if h.action in (Action.ROTATE_LEFT, Action.ROTATE_RIGHT)
        ]
        self.last_turn = ACTION_INDEX[turns[-1]] if turns else -1

    def _known_blocked(
        self, x: NDArray[np.float64], z: NDArray[np.float64], heading: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Whether each imagined pose repeats a move that the history says failed."""
        if self.bumps.shape[0] == 0:
            return np.zeros(x.shape[0], dtype=bool)
        near = np.hypot(x[:, None] - self.bumps[None, :, 0], z[:, None] - self.bumps[None, :, 1])
        turn = np.abs(angle_diff_deg(heading[:, None], self.bumps[None, :, 2]))
        return np.asarray(np.any((near < 0.15) & (turn < 20.0), axis=1))

    def logits(
        self,
        x: NDArray[np.float64],
        z: NDArray[np.float64],
        heading: NDArray[np.float64],
        horizon: NDArray[np.float64],
        t: int,
        prev: NDArray[np.int64],
    ) -> NDArray[np.float64]:
        """prev: the previous action of each sequence (-1 at t = 0)."""
        k = x.shape[0]
        lg = np.tile(PRIOR, (k, 1))
        # Text plans are coherent: a turn tends to continue the same way, rarely reverses.
        lg[:, ROT_L] += np.where(prev == ROT_L, 1.2, np.where(prev == ROT_R, -1.5, 0.0))
        lg[:, ROT_R] += np.where(prev == ROT_R, 1.2, np.where(prev == ROT_L, -1.5, 0.0))
        # Prefer a level camera for walking.
        lg[:, LOOK_U] += np.where(horizon > 0, 1.5, -1.0)
        lg[:, LOOK_D] += np.where(horizon < 0, 1.5, 0.0)
        if t == 0 and self.bumped:
            lg[:, MOVE] -= 3.0
            lg[:, ROT_L] += 1.5
            lg[:, ROT_R] += 1.5
        if t == 0 and self.last_turn >= 0:
            lg[:, self.last_turn] += 1.0 + min(self.recent_bumps, 3) * 0.5
        lg[:, MOVE] -= 4.0 * self._known_blocked(x, z, heading)
        if self.goal is None:
            return self._explore(lg, x, z, heading)
        gx, gy, gz = self.goal
        dist = np.hypot(gx - x, gz - z)
        bearing = np.mod(np.rad2deg(np.arctan2(gx - x, gz - z)), 360.0)
        err = angle_diff_deg(bearing, heading)  # > 0: the goal is to the right
        aligned = np.cos(np.deg2rad(np.clip(err, -90, 90)))
        # Stuck in one place for several steps, a reflecting model stops insisting on the
        # straight line to the goal and considers turning away from it.
        pull = 1.0 / (1.0 + self.stuck / 3.0)
        lg[:, MOVE] += pull * (2.5 * aligned - 1.5 * (np.abs(err) > 30))
        lg[:, ROT_R] += pull * np.clip(err / 20.0, -2.0, 2.5)
        lg[:, ROT_L] += pull * np.clip(-err / 20.0, -2.0, 2.5)
        near = dist < REACH_M
        lg[near, MOVE] -= 2.0
        if self.pickup:
            below = np.rad2deg(np.arctan2(CAMERA_HEIGHT_M - gy, np.maximum(dist, 0.05)))
            need_down = (below - horizon) > 40.0
            lg[:, LOOK_D] += np.where(near & need_down, 4.0, 0.0)
            lg[:, PICK] += np.where(near & ~need_down, 8.0, 0.0)
        return lg

    def _explore(
        self,
        lg: NDArray[np.float64],
        x: NDArray[np.float64],
        z: NDArray[np.float64],
        heading: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        lg[:, MOVE] += 0.5
        lg[:, ROT_L] += 0.4
        lg[:, ROT_R] += 0.4
        if self.recent.shape[0]:
            rad = np.deg2rad(heading)
            ax = x + 1.0 * np.sin(rad)
            az = z + 1.0 * np.cos(rad)
            d = np.min(
                np.hypot(
                    ax[:, None] - self.recent[None, :, 0], az[:, None] - self.recent[None, :, 1]
                ),
                axis=1,
            )
            lg[:, MOVE] -= 1.2 * (d < 0.5)
        return lg


def imagine(
    action: NDArray[np.int64],
    x: NDArray[np.float64],
    z: NDArray[np.float64],
    heading: NDArray[np.float64],
    horizon: NDArray[np.float64],
) -> None:
    """Dead-reckon the pose a text model would assume after each action (in place)."""
    mv = action == MOVE
    rad = np.deg2rad(heading[mv])
    x[mv] += MOVE_STEP_M * np.sin(rad)
    z[mv] += MOVE_STEP_M * np.cos(rad)
    heading[action == ROT_R] += ROTATE_STEP_DEG
    heading[action == ROT_L] -= ROTATE_STEP_DEG
    np.mod(heading, 360.0, out=heading)
    horizon[action == LOOK_D] += LOOK_STEP_DEG
    horizon[action == LOOK_U] -= LOOK_STEP_DEG
    np.clip(horizon, -30.0, 60.0, out=horizon)


def sample_sequences(
    request: ProposeRequest, policy: HeuristicPolicy | None = None
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(K, H) action indices and (K, H) per-action log-probabilities under `policy`
    (default: the heuristic's, for the request)."""
    k, h = request.k, request.h
    if policy is None:
        policy = HeuristicPolicy(request)
    s = request.state
    x = np.full(k, s.position.x)
    z = np.full(k, s.position.z)
    heading = np.full(k, float(s.rotation) % 360.0)
    horizon = np.full(k, float(s.horizon))
    u = np.random.default_rng(np.random.SeedSequence([request.seed, 11])).random((k, h))
    actions = np.empty((k, h), dtype=np.int64)
    logps = np.empty((k, h))
    prev = np.full(k, -1, dtype=np.int64)
    for t in range(h):
        lg = policy.logits(x, z, heading, horizon, t, prev)
        probs = nucleus_probs(lg, request.temperature, request.top_p)
        a = sample_rows(probs, u[:, t])
        actions[:, t] = a
        logps[:, t] = log_softmax(lg)[np.arange(k), a]
        imagine(a, x, z, heading, horizon)
        prev = a
    return actions, logps


class HeuristicProposer:
    name = "heuristic"
    version = VERSION
    local = True

    async def propose(self, request: ProposeRequest) -> ProposeResponse:
        return self.propose_sync(request)

    def policy(self, request: ProposeRequest) -> HeuristicPolicy:
        """The policy the sequences are sampled from (subclasses read more of the request)."""
        return HeuristicPolicy(request)

    def propose_sync(self, request: ProposeRequest) -> ProposeResponse:
        t0 = time.perf_counter()
        actions, logps = sample_sequences(request, self.policy(request))
        seqs = []
        for row, lp in zip(actions, logps, strict=True):
            acts = [ACTIONS[int(i)] for i in row]
            total = float(np.sum(lp))
            seqs.append(
                ProposedSequence(
                    actions=acts,
                    logprob=total,
                    mean_logprob=total / len(acts),
                    text=", ".join(a.value for a in acts),
                )
            )
        return ProposeResponse(
            sequences=seqs,
            backend=self.name,
            model=self.version,
            prompt_version=None,
            elapsed_ms=(time.perf_counter() - t0) * 1000,
        )
