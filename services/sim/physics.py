"""Vectorised geometry kernels: circle-versus-box collisions and line of sight.

Every function works on arrays of agents at once, so that the batch rollout and the
single-agent world run the very same arithmetic (and agree bit for bit).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def circle_box_gap(xz: FloatArray, boxes: FloatArray) -> FloatArray:
    """Distance from each point to each box footprint: (K, 2) x (N, 4) -> (K, N); 0 inside."""
    x = xz[:, 0:1]
    z = xz[:, 1:2]
    dx = np.maximum(np.maximum(boxes[None, :, 0] - x, 0.0), x - boxes[None, :, 2])
    dz = np.maximum(np.maximum(boxes[None, :, 1] - z, 0.0), z - boxes[None, :, 3])
    return np.asarray(np.sqrt(dx * dx + dz * dz))


def first_blocker(xz: FloatArray, boxes: FloatArray, radius: float) -> IntArray:
    """Index of the box each circle overlaps most deeply, or -1 where it is free."""
    if boxes.shape[0] == 0:
        return np.full(xz.shape[0], -1, dtype=np.int64)
    gap = circle_box_gap(xz, boxes)
    idx = np.argmin(gap, axis=1)
    hit = gap[np.arange(xz.shape[0]), idx] < radius
    return np.where(hit, idx, -1).astype(np.int64)


def segment_hits_boxes(
    start: FloatArray, end: FloatArray, boxes: FloatArray, eps: float = 1e-9
) -> NDArray[np.bool_]:
    """Whether each 2-D segment start->end crosses each box: (K, 2), (K, 2), (N, 4) -> (K, N).

    Slab test on the parametric segment p(t) = start + t (end - start), t in [0, 1].
    """
    d = end - start
    inv = np.where(np.abs(d) < eps, np.inf, 1.0 / np.where(np.abs(d) < eps, 1.0, d))
    lo = boxes[None, :, 0:2]
    hi = boxes[None, :, 2:4]
    s = start[:, None, :]
    with np.errstate(invalid="ignore"):
        t1 = (lo - s) * inv[:, None, :]
        t2 = (hi - s) * inv[:, None, :]
    # Where the segment is parallel to an axis, the slab is either always or never crossed.
    parallel = np.abs(d)[:, None, :] < eps
    inside = (s >= lo) & (s <= hi)
    tmin = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    tmax = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    t_enter = np.max(tmin, axis=2)
    t_exit = np.min(tmax, axis=2)
    return np.asarray((t_enter <= t_exit) & (t_exit >= 0.0) & (t_enter <= 1.0))


def wrap_degrees(deg: FloatArray) -> FloatArray:
    """Wrap angles into [0, 360), rounding away float noise so 15-degree steps stay exact."""
    out = np.mod(np.round(deg, 9), 360.0)
    return np.where(out >= 360.0, out - 360.0, out)


def bearing_deg(src: FloatArray, dst: FloatArray) -> FloatArray:
    """Heading (0 = +z, clockwise) from src to dst, in [0, 360)."""
    d = dst - src
    return np.mod(np.rad2deg(np.arctan2(d[..., 0], d[..., 1])), 360.0)


def angle_diff_deg(a: FloatArray, b: FloatArray) -> FloatArray:
    """Signed smallest difference a - b in (-180, 180]."""
    return (a - b + 180.0) % 360.0 - 180.0
