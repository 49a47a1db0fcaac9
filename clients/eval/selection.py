"""Choosing the weights from a grid run: the rule, in one place."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from clients.eval.runner import MethodConfig

Aggregate = Mapping[str, tuple[float, float]]


def rank_configs(
    configs: Sequence[MethodConfig], aggs: Mapping[str, Aggregate]
) -> list[MethodConfig]:
    """Best first: highest mean success, then fewest collisions, then highest SPL, then order.

    Success is the paper's headline metric; collisions break ties because the method exists to
    avoid them; SPL last. Configs without results are left out.
    """
    order = {c.name: i for i, c in enumerate(configs)}
    ranked = [c for c in configs if c.name in aggs]

    def key(c: MethodConfig) -> tuple[float, float, float, int]:
        a = aggs[c.name]
        return (-a["success"][0], a["collisions"][0], -a["spl"][0], order[c.name])

    return sorted(ranked, key=key)
