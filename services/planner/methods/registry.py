"""Method name -> implementation."""

from __future__ import annotations

from services.common.schemas.plan import Method
from services.planner.methods.base import PlanningMethod
from services.planner.methods.counterfactual import Counterfactual
from services.planner.methods.greedy import Greedy
from services.planner.methods.heuristic_only import HeuristicOnly
from services.planner.methods.mcts import MCTS
from services.planner.methods.random_pick import RandomPick


def build_methods() -> dict[Method, PlanningMethod]:
    return {
        Method.COUNTERFACTUAL: Counterfactual(),
        Method.GREEDY: Greedy(),
        Method.RANDOM: RandomPick(),
        Method.MCTS: MCTS(),
        Method.HEURISTIC_ONLY: HeuristicOnly(),
    }
