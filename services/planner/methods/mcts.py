"""MCTS baseline: K rollouts (the request's `k`; 50 in the paper) of horizon H, UCB1 with
C = 1.4, through the same executor.

The tree is over action prefixes from the current state. Selection follows UCB1; the first
untried action of a node is expanded; the rest of the horizon is filled by a uniform random
default policy; the full sequence is simulated and scored with the planner's own score, and
the score is backed up along the prefix. Rollouts run in waves (10, or fewer so that there
are at least 5) so that the executor can simulate them in parallel; nodes chosen earlier in
a wave carry a virtual loss so that a wave spreads out. The answer is the most visited root action.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from services.common.actions import Action
from services.common.schemas.inference import ProposedSequence
from services.planner.methods.base import Decision, StepContext
from services.planner.methods.evaluate import simulate_and_score

WAVE = 10
MIN_WAVES = 5  # the paper's 50 rollouts: 5 waves of 10; 10 rollouts: 5 waves of 2
UCB_C = 1.4
VIRTUAL_LOSS = 1.0
NAV_ACTIONS = (Action.MOVE_AHEAD, Action.ROTATE_LEFT, Action.ROTATE_RIGHT)
PICKUP_ACTIONS = (*NAV_ACTIONS, Action.LOOK_DOWN, Action.PICKUP)


@dataclass
class Node:
    visits: float = 0.0
    value: float = 0.0
    children: dict[Action, Node] = field(default_factory=dict)

    def mean(self) -> float:
        return self.value / self.visits if self.visits else 0.0


def _score_or_worst(score: float | None) -> float:
    return -math.inf if score is None else score


def ucb1(parent: Node, child: Node, c: float = UCB_C) -> float:
    if child.visits == 0:
        return math.inf
    return child.mean() + c * math.sqrt(math.log(max(parent.visits, 1.0)) / child.visits)


class MCTS:
    name = "mcts"

    def __init__(self, wave: int = WAVE) -> None:
        self.wave = wave

    def _select(
        self, root: Node, actions: tuple[Action, ...], h: int, rng: np.random.Generator
    ) -> tuple[list[Action], int]:
        """One prefix by UCB1 (expanding one new node), then a random completion to length H.

        Returns the sequence and the length of its prefix in the tree.
        """
        node = root
        seq: list[Action] = []
        path = [root]
        while len(seq) < h:
            untried = [a for a in actions if a not in node.children]
            if untried:
                a = untried[int(rng.integers(len(untried)))]
                node.children[a] = Node()
                seq.append(a)
                path.append(node.children[a])
                break
            parent = node
            a = max(actions, key=lambda x: (ucb1(parent, parent.children[x]), -actions.index(x)))
            node = node.children[a]
            seq.append(a)
            path.append(node)
        for n in path:  # virtual loss until the wave's results are in
            n.visits += 1
            n.value -= VIRTUAL_LOSS
        prefix = len(seq)
        seq += [actions[int(i)] for i in rng.integers(len(actions), size=h - prefix)]
        return seq, prefix

    @staticmethod
    def _backup(root: Node, seq: list[Action], prefix: int, reward: float) -> None:
        """Undo the virtual loss and add the reward along the tree prefix only."""
        node = root
        node.value += VIRTUAL_LOSS + reward
        for a in seq[:prefix]:
            node = node.children[a]
            node.value += VIRTUAL_LOSS + reward

    async def choose(self, ctx: StepContext) -> Decision:
        r = ctx.request
        actions = PICKUP_ACTIONS if r.goal.type == "pickup" else NAV_ACTIONS
        lp = -math.log(len(actions))
        rng = np.random.default_rng(np.random.SeedSequence([r.seed, 41]))
        root = Node()
        all_candidates = []
        rollouts, sim_ms, score_ms = 0, 0.0, 0.0
        degraded: list[str] = []
        done = 0
        budget = r.k  # rollouts: the same simulator budget as best-of-K at that K
        # At least MIN_WAVES waves: within a wave the selection sees only virtual losses, so a
        # budget spent in one wave would pick the "most visited" action by tie-breaking alone.
        wave = max(1, min(self.wave, budget // MIN_WAVES))
        while done < budget:
            n = min(wave, budget - done)
            picked = [self._select(root, actions, r.h, rng) for _ in range(n)]
            seqs = [s for s, _ in picked]
            props = [
                ProposedSequence(actions=s, logprob=lp * len(s), mean_logprob=lp) for s in seqs
            ]
            ev = await simulate_and_score(ctx, props)
            # Each scored sequence is one MCTS rollout (identical ones share a simulation).
            rollouts += sum(1 for c in ev.candidates if c.score is not None)
            sim_ms += ev.simulate_ms
            score_ms += ev.score_ms
            degraded += [d for d in ev.degraded if d not in degraded]
            for (s, prefix), c in zip(picked, ev.candidates, strict=True):
                # A rollout that missed its deadline counts as a bad outcome.
                self._backup(root, s, prefix, c.score if c.score is not None else -3.0)
            all_candidates += ev.candidates
            done += n
        best_action = max(
            root.children, key=lambda a: (root.children[a].visits, root.children[a].mean())
        )
        chosen = max(
            (i for i, c in enumerate(all_candidates) if c.actions[0] == best_action),
            key=lambda i: (_score_or_worst(all_candidates[i].score), -i),
        )
        return Decision(
            chosen=chosen,
            candidates=all_candidates,
            rollouts=rollouts,
            degraded=degraded,
            simulate_ms=sim_ms,
            score_ms=score_ms,
        )
