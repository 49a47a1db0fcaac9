"""Temperature and nucleus (top-p) sampling over a small vocabulary, vectorised over K rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def log_softmax(logits: NDArray[np.float64]) -> NDArray[np.float64]:
    m = np.max(logits, axis=-1, keepdims=True)
    z = logits - m
    return np.asarray(z - np.log(np.sum(np.exp(z), axis=-1, keepdims=True)))


def nucleus_probs(
    logits: NDArray[np.float64], temperature: float, top_p: float
) -> NDArray[np.float64]:
    """The distribution actually sampled from: softmax(logits / T) cut to its top-p nucleus.

    T = 0 is greedy (all mass on the argmax). The nucleus is the smallest set of the most
    probable tokens whose mass reaches top_p, as in Holtzman et al. (2020).
    """
    k, _v = logits.shape
    if temperature <= 0.0:
        out = np.zeros_like(logits)
        out[np.arange(k), np.argmax(logits, axis=1)] = 1.0
        return out
    p = np.exp(log_softmax(logits / temperature))
    order = np.argsort(-p, axis=1, kind="stable")
    sorted_p = np.take_along_axis(p, order, axis=1)
    before = np.cumsum(sorted_p, axis=1) - sorted_p
    keep_sorted = before < top_p  # the first token is always kept
    keep = np.zeros_like(keep_sorted)
    np.put_along_axis(keep, order, keep_sorted, axis=1)
    q = np.where(keep, p, 0.0)
    return np.asarray(q / np.sum(q, axis=1, keepdims=True))


def sample_rows(probs: NDArray[np.float64], uniforms: NDArray[np.float64]) -> NDArray[np.int64]:
    """Inverse-CDF sampling: one index per row from one uniform per row."""
    cdf = np.cumsum(probs, axis=1)
    cdf[:, -1] = 1.0
    return np.asarray(np.argmax(uniforms[:, None] < cdf, axis=1), dtype=np.int64)
