"""The `looking` proposer: the heuristic stand-in, plus what a vision-language model reads off
the agent's frame.

A model like LLaVA is shown the RGB frame with the prompt: it sees the free floor ahead, the
wall it is about to walk into, a doorway to one side, the target across the room. This
proposer reads the same things from the frame the agent sent, from first principles:

- free space, from the planar depth frame: every pixel is lifted to a 3-D point (the pinhole
  camera of `fov_deg` at the request's pose and horizon); points between FLOOR_EPS_M and
  BODY_TOP_M above the floor are obstacles at the agent's height. For each image column the
  nearest such point is kept. "How far is it clear" along a heading is the distance the
  agent's circle (AGENT_RADIUS_M + CLEAR_MARGIN_M) can travel before it meets one of them;
  `bands` gives it for the headings of the left, centre and right thirds of the image;
- the target, from the RGB frame: pixels within COLOUR_TOL of the embedded renderer's
  colour for the target type (services/sim/palette.py, in its four face shadings), as a model
  recognises an object by its look. The largest run of columns holding them gives its
  bearing; their median 3-D point (depth) or the floor under their lowest pixel (RGB only)
  its place.

It then proposes as the heuristic does (same sampling, same seeds => same output, the
log-likelihood under the untempered policy, the same reactions to bumps in its history), with
the heuristic's logits shifted by what it saw, at every pose it imagines along a sequence:
- MoveAhead: -BLOCKED when the frame shows it blocked within one step, +ROOM_GAIN times the
  clear share of ROOM_M otherwise;
- RotateLeft / RotateRight: +OPEN_GAIN times how much more room the left / right band has
  than the heading (negative toward a closer wall);
- a target it sees and its belief does not hold becomes its goal (the heuristic's pull).
Headings outside the frame's field of view are unknown to it: no shift there.

Without a frame in the request (no image_b64 and no depth_b64) it is exactly the heuristic:
the same sequences and log-probabilities for the same request. A frame it cannot decode, of
the wrong size or too small to read raises BadFrame (the services answer 422, naming the
field). Its failure modes are in docs/planner.md ("The looking proposer").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from services.common.actions import MOVE_STEP_M
from services.common.images import BadInput, decode_depth, decode_image
from services.common.schemas.inference import ProposeRequest
from services.policies.heuristic import MOVE, ROT_L, ROT_R, HeuristicPolicy, HeuristicProposer
from services.sim.camera import Intrinsics, camera_pose, pixel_rays
from services.sim.palette import (
    SHADE_BOTTOM,
    SHADE_SIDE_X,
    SHADE_SIDE_Z,
    SHADE_TOP,
    shaded,
    type_rgb,
)
from services.sim.physics import angle_diff_deg
from services.sim.scene import AGENT_RADIUS_M, CAMERA_HEIGHT_M

VERSION: Final = "looking-1"
MIN_SIDE_PX: Final = 8  # a frame narrower or lower than this is refused
FLOOR_EPS_M: Final = 0.05  # lower points are the floor (leaves room for depth noise)
BODY_TOP_M: Final = CAMERA_HEIGHT_M + 0.2  # the agent's height: higher points do not block
CLEAR_MARGIN_M: Final = 0.05  # kept between the agent's circle and what it sees
ROOM_M: Final = 2.0  # more clear floor than this reads as "open"
BLOCKED: Final = 4.0  # as the heuristic's penalty for a move its history says failed
ROOM_GAIN: Final = 1.0
OPEN_GAIN: Final = 1.5
COLOUR_TOL: Final = 10  # per channel, 0..255
MIN_TARGET_PX: Final = 4  # fewer matching pixels are not a sighting
SHADES: Final = (SHADE_TOP, SHADE_SIDE_X, SHADE_SIDE_Z, SHADE_BOTTOM)


class BadFrame(BadInput):
    """A frame the proposer cannot read; `field` is image_b64 or depth_b64."""


@dataclass(frozen=True)
class Sighting:
    """The target as seen: where it is believed, which third of the frame, how many pixels."""

    position: tuple[float, float, float]
    bearing_deg: float  # world heading from the agent to it
    side: str  # left, centre, right
    pixels: int
    from_depth: bool  # False: placed on the floor under its lowest pixel (RGB only)


@dataclass(frozen=True)
class FrameReading:
    """What the proposer takes from one frame, in the world frame of the request's pose."""

    x: float
    z: float
    heading: float
    half_fov_deg: float  # half the horizontal field of view
    band_offset_deg: float  # heading offset of the centre of the left / right third
    obstacles: NDArray[np.float64]  # (N, 2) x, z: the nearest obstacle point of each column
    has_depth: bool
    target: Sighting | None

    def clear_m(
        self, x: NDArray[np.float64], z: NDArray[np.float64], heading: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """How far each pose's circle can move along its heading before it meets a seen
        obstacle (inf: nothing seen in the way; nan: the heading is outside the view, or the
        frame had no depth)."""
        out = np.full(x.shape[0], np.nan)
        if not self.has_depth:
            return out
        seen = np.abs(angle_diff_deg(heading, np.full_like(heading, self.heading)))
        seen_mask = seen <= self.half_fov_deg
        if self.obstacles.shape[0] == 0:
            out[seen_mask] = np.inf
            return out
        rad = np.deg2rad(heading)
        dx, dz = np.sin(rad), np.cos(rad)
        rx = self.obstacles[None, :, 0] - x[:, None]
        rz = self.obstacles[None, :, 1] - z[:, None]
        fwd = rx * dx[:, None] + rz * dz[:, None]
        lat = rx * dz[:, None] - rz * dx[:, None]
        r = AGENT_RADIUS_M + CLEAR_MARGIN_M
        inside = (fwd > 0.0) & (np.abs(lat) < r)
        reach = fwd - np.sqrt(np.maximum(r * r - lat * lat, 0.0))
        clear = np.min(np.where(inside, reach, np.inf), axis=1)
        out[seen_mask] = np.maximum(clear[seen_mask], 0.0)
        return out

    def bands(self) -> tuple[float, float, float]:
        """Clear metres toward the left, centre and right thirds of the frame (nan: no depth)."""
        h = self.heading
        heads = np.array([h - self.band_offset_deg, h, h + self.band_offset_deg]) % 360.0
        c = self.clear_m(np.full(3, self.x), np.full(3, self.z), heads)
        return float(c[0]), float(c[1]), float(c[2])


def read_frame(request: ProposeRequest) -> FrameReading | None:
    """The request's frame read, or None when it carries none; BadFrame when it cannot be."""
    if request.image_b64 is None and request.depth_b64 is None:
        return None
    rgb = None
    if request.image_b64 is not None:
        try:
            rgb = np.asarray(decode_image(request.image_b64), dtype=np.uint8)
        except BadInput as exc:
            raise BadFrame(str(exc), "image_b64") from None
    shape = None if rgb is None else (int(rgb.shape[0]), int(rgb.shape[1]))
    depth = None
    if request.depth_b64 is not None:
        try:
            depth = decode_depth(request.depth_b64, shape)
        except BadInput as exc:
            raise BadFrame(str(exc), "depth_b64") from None
    if shape is None:
        assert depth is not None  # one of the two is there
        shape = (int(depth.shape[0]), int(depth.shape[1]))
    hw = shape
    if min(hw) < MIN_SIDE_PX:
        field = "image_b64" if rgb is not None else "depth_b64"
        raise BadFrame(
            f"frame is {hw[1]}x{hw[0]} pixels: at least {MIN_SIDE_PX} on each side", field
        )
    s = request.state
    intr = Intrinsics.from_vfov(hw[1], hw[0], request.fov_deg)
    heading = float(s.rotation) % 360.0
    pose = camera_pose(s.position.x, s.position.z, heading, float(s.horizon), CAMERA_HEIGHT_M)
    rays = pixel_rays(intr, pose)  # (H, W, 3), scaled so that depth is the ray parameter
    obstacles = np.zeros((0, 2))
    points = None
    if depth is not None:
        ok = np.isfinite(depth) & (depth > 0.0)  # a missing reading is no reading
        d = np.where(ok, depth, 0.0).astype(np.float64)
        points = pose.position[None, None, :] + d[:, :, None] * rays
        height = points[:, :, 1]
        rng = np.hypot(points[:, :, 0] - s.position.x, points[:, :, 2] - s.position.z)
        blocking = ok & (height > FLOOR_EPS_M) & (height < BODY_TOP_M)
        rng = np.where(blocking, rng, np.inf)
        row = np.argmin(rng, axis=0)
        cols = np.arange(hw[1])
        has = np.isfinite(rng[row, cols])
        obstacles = points[row[has], cols[has]][:, [0, 2]]
        points = np.where(ok[:, :, None], points, np.nan)
    target = None
    if rgb is not None:
        target = _sight(rgb, request.goal.object_type, rays, points, pose.position)
    return FrameReading(
        x=s.position.x,
        z=s.position.z,
        heading=heading,
        half_fov_deg=intr.hfov_deg / 2,
        band_offset_deg=math.degrees(math.atan(hw[1] / (3 * intr.fx))),
        obstacles=obstacles,
        has_depth=depth is not None,
        target=target,
    )


def target_mask(rgb: NDArray[np.uint8], object_type: str) -> NDArray[np.bool_]:
    """Pixels that look like the type: within COLOUR_TOL of one of its face shadings."""
    base = type_rgb(object_type)
    img = rgb.astype(np.int16)
    mask = np.zeros(rgb.shape[:2], dtype=bool)
    for f in SHADES:
        ref = np.array(shaded(base, f), dtype=np.int16)
        mask |= np.max(np.abs(img - ref), axis=2) <= COLOUR_TOL
    return mask


def _sight(
    rgb: NDArray[np.uint8],
    object_type: str,
    rays: NDArray[np.float64],
    points: NDArray[np.float64] | None,
    origin: NDArray[np.float64],
) -> Sighting | None:
    mask = target_mask(rgb, object_type)
    if int(mask.sum()) < MIN_TARGET_PX:
        return None
    # The largest run of neighbouring columns that hold matching pixels: one object.
    per_col = mask.sum(axis=0)
    peak = int(np.argmax(per_col))
    lo, hi = peak, peak
    while lo > 0 and per_col[lo - 1] > 0:
        lo -= 1
    while hi < per_col.size - 1 and per_col[hi + 1] > 0:
        hi += 1
    run = np.zeros_like(mask)
    run[:, lo : hi + 1] = mask[:, lo : hi + 1]
    n = int(run.sum())
    if n < MIN_TARGET_PX:
        return None
    centre = (lo + hi + 1) / 2 / mask.shape[1]
    side = "left" if centre < 1 / 3 else "right" if centre > 2 / 3 else "centre"
    pos = None
    if points is not None:
        pts = points[run]
        pts = pts[np.isfinite(pts[:, 0])]
        if pts.shape[0]:
            m = np.median(pts, axis=0)
            pos, from_depth = (float(m[0]), float(m[1]), float(m[2])), True
    if pos is None:
        # No depth: the floor under its lowest pixel (an object on a table reads farther).
        rows = np.nonzero(run.any(axis=1))[0]
        bottom = int(rows.max())
        cols = np.nonzero(run[bottom])[0]
        ray = rays[bottom, int(cols[len(cols) // 2])]
        if ray[1] < -1e-6:
            t = origin[1] / -ray[1]
        else:  # at or above the horizon: no floor under it, a guess at ROOM_M
            t = ROOM_M / max(math.hypot(ray[0], ray[2]), 1e-6)
        p = origin + t * ray
        pos, from_depth = (float(p[0]), 0.0, float(p[2])), False
    bearing = math.degrees(math.atan2(pos[0] - origin[0], pos[2] - origin[2])) % 360.0
    return Sighting(position=pos, bearing_deg=bearing, side=side, pixels=n, from_depth=from_depth)


class LookingPolicy(HeuristicPolicy):
    """The heuristic's logits, shifted by what the frame shows at each imagined pose."""

    def __init__(self, request: ProposeRequest, view: FrameReading) -> None:
        super().__init__(request)
        self.view = view
        if self.goal is None and view.target is not None:
            self.goal = view.target.position

    def logits(
        self,
        x: NDArray[np.float64],
        z: NDArray[np.float64],
        heading: NDArray[np.float64],
        horizon: NDArray[np.float64],
        t: int,
        prev: NDArray[np.int64],
    ) -> NDArray[np.float64]:
        lg = super().logits(x, z, heading, horizon, t, prev)
        v = self.view
        if not v.has_depth:
            return lg
        off = v.band_offset_deg
        clear_ahead = v.clear_m(x, z, heading)
        ahead = _room(clear_ahead)
        left = _room(v.clear_m(x, z, np.mod(heading - off, 360.0)))
        right = _room(v.clear_m(x, z, np.mod(heading + off, 360.0)))
        blocked = clear_ahead < MOVE_STEP_M
        lg[:, MOVE] += np.where(np.isnan(ahead), 0.0, ROOM_GAIN * ahead)
        lg[:, MOVE] -= BLOCKED * blocked
        lg[:, ROT_L] += np.nan_to_num(OPEN_GAIN * (left - ahead), nan=0.0)
        lg[:, ROT_R] += np.nan_to_num(OPEN_GAIN * (right - ahead), nan=0.0)
        return lg


def _room(clear: NDArray[np.float64]) -> NDArray[np.float64]:
    """Clear metres as a share of ROOM_M, 0..1 (nan stays nan: unknown)."""
    return np.minimum(clear, ROOM_M) / ROOM_M


class LookingProposer(HeuristicProposer):
    name = "looking"
    version = VERSION

    def policy(self, request: ProposeRequest) -> HeuristicPolicy:
        view = read_frame(request)
        return HeuristicPolicy(request) if view is None else LookingPolicy(request, view)
