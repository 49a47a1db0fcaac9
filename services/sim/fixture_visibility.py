"""Which fixtures and furniture the agent sees, by AI2-THOR's rule for objects.

A box is visible when its footprint is within visibilityDistance of the agent's centre and one
of six points on it (the footprint point nearest the agent, the centre and the four corners,
each at the height on the box nearest the camera's line of sight) is inside the view cone with
no taller box in between. The kernel's `visible_mask` does the same for the small objects;
fixtures are large, so one centre point would miss most of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from services.sim.dynamics import Statics
from services.sim.physics import angle_diff_deg, bearing_deg, circle_box_gap, segment_hits_boxes
from services.sim.scene import Box
from services.sim.world import World


def fixtures_visible(world: World, indices: Sequence[int]) -> NDArray[np.bool_]:
    """(N,) whether the agent sees each box `scene.layout.boxes[i]`, i in `indices`."""
    st = world.state
    return boxes_visible(
        world.statics,
        world.scene.layout.boxes,
        st.xz[0],
        float(st.heading[0]),
        float(st.horizon[0]),
        indices,
    )


def boxes_visible(
    st: Statics,
    boxes: Sequence[Box],
    agent: NDArray[np.float64],
    heading_deg: float,
    horizon_deg: float,
    indices: Sequence[int],
) -> NDArray[np.bool_]:
    """(N,) whether an agent at `agent` (x, z) with this heading and camera pitch sees each
    box `boxes[i]`, i in `indices`; `st` is built from the layout of `boxes`."""
    out = np.zeros(len(indices), dtype=bool)
    every = np.asarray(indices, dtype=np.int64)
    gap = circle_box_gap(agent[None, :], st.occluders)[0]  # to every box's footprint
    # Only boxes within reach can be visible: usually a handful, so test those alone.
    near = gap[every] <= st.visibility_distance
    if not near.any():
        return out
    idx = every[near]
    fp = st.occluders[idx]  # (N, 4) xmin, zmin, xmax, zmax
    ylo = np.array([boxes[i].ymin for i in idx])
    yhi = st.occluder_top[idx]
    nearest = np.minimum(np.maximum(agent, fp[:, :2]), fp[:, 2:])
    centre = (fp[:, :2] + fp[:, 2:]) / 2
    corners = fp[:, [[0, 1], [2, 1], [0, 3], [2, 3]]]  # (N, 4, 2)
    pts = np.concatenate([nearest[:, None], centre[:, None], corners], axis=1)  # (N, 6, 2)
    delta = pts - agent
    dist = np.hypot(delta[..., 0], delta[..., 1])
    horizon = horizon_deg
    cam = st.camera_height
    # The height on the box closest to where the line of sight passes at that distance.
    sight = cam - dist * np.tan(np.deg2rad(np.clip(horizon, -89.0, 89.0)))
    h = np.clip(sight, ylo[:, None], yhi[:, None])
    pitch = np.rad2deg(np.arctan2(cam - h, np.maximum(dist, 1e-6)))
    yaw = np.abs(angle_diff_deg(bearing_deg(agent, pts), np.array([heading_deg])))
    in_view = (yaw <= st.hfov_deg / 2) & (np.abs(pitch - horizon) <= st.vfov_deg / 2)
    box_of, sample = np.nonzero(in_view)
    if box_of.size == 0:
        return out
    # What can hide a point: the other boxes no further away than it, and taller than it.
    ends = agent + (pts[box_of, sample] - agent) * 0.98
    height = h[box_of, sample]
    blockers = np.flatnonzero(gap <= dist[box_of, sample].max())
    crosses = segment_hits_boxes(
        np.repeat(agent[None, :], ends.shape[0], axis=0), ends, st.occluders[blockers]
    )
    hides = crosses & (st.occluder_top[blockers][None, :] > height[:, None])
    hides &= blockers[None, :] != idx[box_of][:, None]
    seen = np.zeros(idx.size, dtype=bool)
    np.logical_or.at(seen, box_of, ~hides.any(axis=1))
    out[near] = seen
    return out
