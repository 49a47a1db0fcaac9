# ruff: noqa: E501
"""The evaluation suites: which method configurations each table runs, and the paper's numbers.

Paper numbers are (mean, std across seeds) from Tables 1 and 2 of the seed paper; the K sweep's
K=1 and K=30 success rates come from section 4.1 (67.3 and 76.3).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

from clients.eval.runner import MethodConfig
from services.common.schemas.inference import GREEDY_TEMPERATURE

FULL = MethodConfig("Ours(K=10)", "counterfactual", k=10, h=5)
GREEDY = MethodConfig("Greedy CoT", "greedy", k=1, h=5, temperature=GREEDY_TEMPERATURE)

PAPER_TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "Greedy CoT": {"success": (67.3, 2.1), "collisions": (4.6, 0.3), "safe": (29.3, 1.8), "steps": (42.3, 3.2), "spl": (0.52, 0.03)},
    "Random(K=10)": {"success": (60.7, 2.4), "collisions": (5.3, 0.4), "safe": (23.3, 2.1), "steps": (45.1, 3.5), "spl": (0.45, 0.04)},
    "MCTS(50)": {"success": (71.3, 1.9), "collisions": (3.8, 0.3), "safe": (36.0, 2.0), "steps": (40.8, 2.9), "spl": (0.58, 0.03)},
    "Ours(K=5)": {"success": (72.7, 1.9), "collisions": (3.5, 0.2), "safe": (40.0, 2.2), "steps": (39.7, 2.8), "spl": (0.61, 0.03)},
    "Ours(K=10)": {"success": (75.3, 1.8), "collisions": (3.3, 0.2), "safe": (42.7, 2.0), "steps": (38.9, 2.7), "spl": (0.64, 0.03)},
    "Ours(K=20)": {"success": (76.0, 1.7), "collisions": (3.2, 0.2), "safe": (44.0, 2.1), "steps": (38.5, 2.6), "spl": (0.65, 0.03)},
}  # fmt: skip

PAPER_TABLE2: dict[str, dict[str, tuple[float, float]]] = {
    "Full (K=10)": {"success": (75.3, 1.8), "collisions": (3.3, 0.2), "safe": (42.7, 2.0), "steps": (38.9, 2.7), "spl": (0.64, 0.03)},
    "No collision": {"success": (73.3, 2.0), "collisions": (5.1, 0.3), "safe": (26.0, 2.3), "steps": (40.2, 3.0), "spl": (0.58, 0.03)},
    "No goal": {"success": (68.7, 2.1), "collisions": (3.6, 0.2), "safe": (38.0, 2.1), "steps": (43.5, 3.1), "spl": (0.53, 0.04)},
    "No consistency": {"success": (74.0, 1.9), "collisions": (3.4, 0.2), "safe": (41.3, 2.1), "steps": (39.5, 2.8), "spl": (0.62, 0.03)},
    "No exploration": {"success": (74.7, 1.9), "collisions": (3.3, 0.2), "safe": (42.0, 2.1), "steps": (39.1, 2.7), "spl": (0.63, 0.03)},
    "Heuristic only": {"success": (64.7, 2.3), "collisions": (4.2, 0.3), "safe": (32.0, 2.4), "steps": (46.8, 3.4), "spl": (0.49, 0.04)},
}  # fmt: skip

# The comparisons the pairwise findings test: the K step, equal compute, the gain over greedy
# decoding, and the proposer that looks against the one that does not. MCTS(10) and Ours(K=50) are not in the paper: their paper cells
# are empty.
TABLE1_PAIRS = (
    ("Ours(K=10)", "Ours(K=20)"),
    ("Ours(K=10)", "MCTS(10)"),
    ("Ours(K=50)", "MCTS(50)"),
    ("Greedy CoT", "Ours(K=10)"),
    ("Greedy CoT", "Greedy CoT (looking)"),
    ("Ours(K=10)", "Ours(K=10) (looking)"),
)
# The rows of Table 2 that are not the paper's, against the full method.
TABLE2_PAIRS = (
    ("Full (K=10)", "Score only"),
    ("Full (K=10)", "Full map"),
)

PAPER_KSWEEP_SUCCESS = {1: 67.3, 5: 72.7, 10: 75.3, 20: 76.0, 30: 76.3}
PAPER_TIME_S = {"Ours(K=10)": 3.32, "MCTS(50)": 3.1}


@dataclass(frozen=True)
class Suite:
    name: str
    configs: tuple[MethodConfig, ...]
    reference: str  # the row every other row is t-tested against
    paper: dict[str, dict[str, tuple[float, float]]]
    default_split: str = "test"
    pairs: tuple[tuple[str, str], ...] = ()  # row pairs the report's pairwise findings test


def table1() -> Suite:
    rows = (
        GREEDY,
        MethodConfig("Random(K=10)", "random", k=10, h=5),
        MethodConfig("MCTS(10)", "mcts", k=10, h=5),
        MethodConfig("MCTS(50)", "mcts", k=50, h=5),
        MethodConfig("Ours(K=5)", k=5),
        FULL,
        MethodConfig("Ours(K=20)", k=20),
        MethodConfig("Ours(K=50)", k=50),
        # The same rows with the proposer that reads the camera frames (docs/planner.md).
        replace(GREEDY, name="Greedy CoT (looking)", proposer="looking"),
        replace(FULL, name="Ours(K=10) (looking)", proposer="looking"),
    )
    return Suite("table1", rows, reference="Greedy CoT", paper=PAPER_TABLE1, pairs=TABLE1_PAIRS)


def table2() -> Suite:
    rows = (
        replace(FULL, name="Full (K=10)"),
        replace(FULL, name="No collision", w_collision=0.0),
        replace(FULL, name="No goal", w_goal=0.0),
        replace(FULL, name="No consistency", w_likelihood=0.0),
        replace(FULL, name="No exploration", w_exploration=0.0),
        MethodConfig("Heuristic only", "heuristic_only", k=10, h=5),
        # Not in the paper: the rule that a predicted collision of the first action is never
        # chosen over a free one, off; and the rollouts given the full map (an oracle).
        replace(FULL, name="Score only", avoid_first_collision=False),
        replace(FULL, name="Full map", belief="full"),
    )
    return Suite("table2", rows, reference="Full (K=10)", paper=PAPER_TABLE2, pairs=TABLE2_PAIRS)


def ksweep() -> Suite:
    rows = tuple(MethodConfig(f"K={k}", k=k) for k in (1, 5, 10, 20, 30))
    paper = {f"K={k}": {"success": (v, float("nan"))} for k, v in PAPER_KSWEEP_SUCCESS.items()}
    return Suite("ksweep", rows, reference="K=10", paper=paper)


GRID_W1 = (0.5, 1.0, 1.5, 2.0)
GRID_W2 = (0.5, 1.0, 1.5)
GRID_W3 = (0.0, 0.3, 0.6)
GRID_W4 = (0.0, 0.05, 0.1, 0.2)


def grid() -> Suite:
    rows = tuple(
        replace(
            FULL,
            name=f"w=({w1:g},{w2:g},{w3:g},{w4:g})",
            w_collision=w1,
            w_goal=w2,
            w_likelihood=w3,
            w_exploration=w4,
        )
        for w1, w2, w3, w4 in itertools.product(GRID_W1, GRID_W2, GRID_W3, GRID_W4)
    )
    assert len(rows) == 144
    return Suite("grid", rows, reference="w=(1.5,1,0.3,0.1)", paper={}, default_split="val")


def sensitivity() -> Suite:
    rows = [replace(FULL, name="Full (K=10)")]
    for field, label in (
        ("w_collision", "w1"),
        ("w_goal", "w2"),
        ("w_likelihood", "w3"),
        ("w_exploration", "w4"),
    ):
        base = getattr(FULL, field)
        for sign, f in (("-20%", 0.8), ("+20%", 1.2)):
            rows.append(replace(FULL, name=f"{label} {sign}", **{field: round(base * f, 6)}))
    return Suite("sensitivity", tuple(rows), reference="Full (K=10)", paper={}, default_split="val")


SUITES = {
    "table1": table1,
    "table2": table2,
    "ksweep": ksweep,
    "grid": grid,
    "sensitivity": sensitivity,
}


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid: {', '.join(SUITES)}")
    return SUITES[name]()


def shrink(suite: Suite, k: int, h: int) -> Suite:
    """The same rows with K and H capped (for tests and smoke runs)."""
    rows = tuple(replace(c, k=min(c.k, k), h=min(c.h, h)) for c in suite.configs)
    return replace(suite, configs=rows)
