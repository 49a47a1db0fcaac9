"""Summary statistics shared by the benchmarks, so their figures mean the same thing."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def percentile(xs: Sequence[float], q: float) -> float:
    """The q-th percentile (0-100), linearly interpolated (numpy's default)."""
    return float(np.percentile(np.asarray(xs, dtype=np.float64), q))
