"""The embedded proposers by name: the in-process planner, the inference service's registry
and the evaluation harness all build them here. The names are the Settings' literal
(services/common/settings.py, EmbeddedProposer)."""

from __future__ import annotations

from services.common.contracts import Proposer
from services.common.settings import EMBEDDED_PROPOSERS


def embedded_proposer(name: str) -> Proposer:
    """`heuristic` (goal, pose, history) or `looking` (that, plus the frames)."""
    if name == "heuristic":
        from services.policies.heuristic import HeuristicProposer

        return HeuristicProposer()
    if name == "looking":
        from services.policies.looking import LookingProposer

        return LookingProposer()
    raise ValueError(f"unknown embedded proposer {name!r}; valid: {', '.join(EMBEDDED_PROPOSERS)}")
