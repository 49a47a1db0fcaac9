"""A fast, flat-shaded ray caster for the embedded simulator's 2.5-D rooms.

Every static thing and every pickupable object is an axis-aligned vertical prism (a footprint
in x-z times a height range) and the floor and ceiling are planes, so a camera ray is split in
two: its horizontal direction decides *which* footprints it crosses and at what horizontal
distances (entry ``r_in``, exit ``r_out``); its vertical slope ``s`` (rise per horizontal metre)
decides whether it meets the side (height at ``r_in`` inside the box's height range), the top or
the bottom of each. That makes a frame cheap:

1. Per horizon (few values), cache per pixel: an azimuth bin, the slope ``1/s``, the factor from
   horizontal distance to planar depth, and the floor/ceiling distance.
2. Per frame, a small (bins x boxes) 2-D slab test along each bin's centre azimuth keeps, per bin,
   only the boxes entered before the nearest full-height wall, at most ``max_candidates``.
3. Per pixel, a 1-D slab test in (horizontal distance, height) against those few candidates,
   all through small lookup tables that stay in cache.

Faces are told apart by their orientation (top / x-facing / z-facing / bottom) so edges read.
Depth of a side face uses the bin centre's entry distance (error below about 1 cm at 5 m with
the default bin density); tops, bottoms, floor and ceiling are exact per pixel.

A held object is drawn wherever the caller puts it (the dynamics keeps it at the hand, ahead
of and below the camera, as ai2thor shows it); pass its index in ``hidden`` to leave it out.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from services.sim.camera import Intrinsics, camera_pose, pixel_rays
from services.sim.palette import (
    SHADE_BOTTOM,
    SHADE_SIDE_X,
    SHADE_SIDE_Z,
    SHADE_TOP,
    shaded,
    type_rgb,
)
from services.sim.scene import CAMERA_HEIGHT_M, Scene, SceneLayout

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I32 = NDArray[np.int32]
U8 = NDArray[np.uint8]
Box2D = tuple[int, int, int, int]

FAR_M: Final = 20.0  # ai2thor's default far plane: depth where a ray meets nothing
_BIG: Final = np.float32(1e9)
_NEAR_REACH_M: Final = 1.0
# Face codes within a box; a pixel's surface code is box * 4 + face.
_TOP, _BOTTOM, _SIDE_X, _SIDE_Z = 0, 1, 2, 3


@dataclass(frozen=True)
class Frame:
    """One rendered view, in ai2thor's formats.

    ``instance_ids`` indexes ``ids`` (-1 for floor and ceiling); ``depth`` is planar z-depth in
    metres, ``FAR_M`` where nothing is hit. Either is None when it was not requested.
    """

    rgb: U8  # (H, W, 3)
    depth: F32 | None  # (H, W)
    instance_ids: I32 | None  # (H, W)
    ids: list[str]

    @cached_property
    def detections(self) -> dict[str, Box2D]:
        """`instance_boxes`, computed on first use and kept."""
        return instance_boxes(self)


def instance_boxes(frame: Frame) -> dict[str, Box2D]:
    """objectId -> (x1, y1, x2, y2) = (cmin, rmin, cmax, rmax), inclusive pixels, as ai2thor.

    Only instances that cover at least one pixel appear.
    """
    if frame.instance_ids is None:
        raise ValueError("this frame was rendered without instances=True")
    ids = frame.instance_ids
    n = len(frame.ids)
    if n == 0:
        return {}
    h, w = ids.shape
    # Which instances occur in each row and in each column: two (lines x n) boolean tables.
    shifted = ids.astype(np.intp) + 1  # 0 is floor/ceiling
    rows = np.zeros((h, n + 1), dtype=bool)
    rows[np.arange(h)[:, None], shifted] = True
    cols = np.zeros((w, n + 1), dtype=bool)
    cols[np.arange(w)[None, :], shifted] = True
    present = rows[:, 1:].any(axis=0)
    out: dict[str, Box2D] = {}
    if not present.any():
        return out
    r_any = rows[:, 1:]
    c_any = cols[:, 1:]
    rmin = np.argmax(r_any, axis=0)
    rmax = h - 1 - np.argmax(r_any[::-1], axis=0)
    cmin = np.argmax(c_any, axis=0)
    cmax = w - 1 - np.argmax(c_any[::-1], axis=0)
    for k in np.flatnonzero(present):
        out[frame.ids[k]] = (int(cmin[k]), int(rmin[k]), int(cmax[k]), int(rmax[k]))
    return out


@dataclass(frozen=True)
class _Rays:
    """Per-pixel ray data for one horizon, independent of position and heading."""

    bin2: NDArray[np.intp]  # (P,) azimuth bin index
    down: NDArray[np.intp]  # (P,) 1 where the ray descends
    inv_s: F32  # (P,) horizontal metres per metre of height (signed, finite)
    inv_nh: F32  # (P,) planar depth per horizontal metre
    r_fc: F32  # (P,) horizontal distance to the floor or ceiling, _BIG if parallel
    fc_code: NDArray[np.intp]  # (P,) surface code of floor or ceiling
    bin_az: F64  # (A,) bin centre azimuths relative to the heading, radians
    view: tuple[float, float, float]  # (lo, hi) azimuths of far-reaching bins; reach of the rest


class Renderer:
    """Renders a layout's boxes plus a scene's pickupable objects at their current positions.

    Build one per scene (it precomputes box arrays, colours and per-horizon ray data) and call
    `render` per view. Thread-compatible, not thread-safe: the per-horizon cache is shared.
    """

    def __init__(
        self,
        layout_or_scene: SceneLayout | Scene,
        width: int = 300,
        height: int = 300,
        vfov_deg: float = 90.0,
        *,
        camera_height: float = CAMERA_HEIGHT_M,
        max_candidates: int = 8,
        bins_per_pixel: float = 2.0,
    ) -> None:
        if isinstance(layout_or_scene, Scene):
            layout, objects = layout_or_scene.layout, layout_or_scene.objects
        else:
            layout, objects = layout_or_scene, ()
        self.layout = layout
        self.intrinsics = Intrinsics.from_vfov(width, height, vfov_deg)
        self.camera_height = float(camera_height)
        self.ceiling = float(layout.ceiling_m)
        self.max_candidates = int(max_candidates)
        self._bin_width = math.radians(self.intrinsics.hfov_deg) / (bins_per_pixel * width)

        boxes = layout.boxes
        self._static = np.array(
            [[b.xmin, b.zmin, b.xmax, b.zmax, b.ymin, b.ymax] for b in boxes], dtype=np.float64
        ).reshape(-1, 6)
        self._n_static = len(boxes)
        self.object_ids = [o.object_id for o in objects]
        self._obj_size = np.array([o.size for o in objects], dtype=np.float64).reshape(-1, 3)
        self._obj_default = np.array([(o.x, o.y, o.z) for o in objects], dtype=np.float64).reshape(
            -1, 3
        )
        self.ids: list[str] = [b.object_id for b in boxes] + self.object_ids
        self._full_height = np.zeros(len(self.ids), dtype=bool)
        self._full_height[: self._n_static] = (self._static[:, 4] <= 1e-6) & (
            self._static[:, 5] >= self.ceiling - 1e-6
        )
        types = [b.object_type for b in boxes] + [o.object_type for o in objects]
        self._lut = _colour_table(types)
        self._rays: dict[float, _Rays] = {}

    # -- per-horizon cache ------------------------------------------------------------------

    def _rays_for(self, horizon_deg: float) -> _Rays:
        key = round(float(horizon_deg), 6)
        cached = self._rays.get(key)
        if cached is None:
            cached = self._build_rays(key)
            self._rays[key] = cached
        return cached

    def _build_rays(self, horizon_deg: float) -> _Rays:
        pose = camera_pose(0.0, 0.0, 0.0, horizon_deg, self.camera_height)
        d = pixel_rays(self.intrinsics, pose).reshape(-1, 3)
        dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
        nh = np.maximum(np.hypot(dx, dz), 1e-12)
        az = np.arctan2(dx, dz)
        lo = float(az.min())
        raw = np.floor((az - lo) / self._bin_width).astype(np.intp)
        # Only bins that hold pixels: looking far down, the rays near the nadir fan out over
        # every azimuth but are few.
        used, bins = np.unique(raw, return_inverse=True)
        bin_az = lo + (used + 0.5) * self._bin_width
        with np.errstate(divide="ignore"):
            inv_s = np.where(np.abs(dy) > 1e-12, nh / np.where(dy == 0, 1.0, dy), 1e12)
        inv_s = np.clip(inv_s, -1e12, 1e12)
        h = self.camera_height
        down = dy < 0
        r_fc = np.where(down, -h * inv_s, (self.ceiling - h) * inv_s)
        r_fc = np.where(np.abs(dy) > 1e-12, r_fc, float(_BIG))
        n_codes = 4 * len(self.ids)
        # Steep rays meet the floor close by: they may fan out over every azimuth (looking down
        # past the nadir), but only boxes within their short reach matter to them.
        reach = np.zeros(used.size)
        np.maximum.at(reach, bins, np.minimum(r_fc, 1e6))
        far = reach > _NEAR_REACH_M
        view = (
            float(bin_az[far].min()) if far.any() else 0.0,
            float(bin_az[far].max()) if far.any() else 0.0,
            float(reach[~far].max()) if (~far).any() else 0.0,
        )
        return _Rays(
            bin2=bins.astype(np.intp),
            down=down.astype(np.intp),
            inv_s=inv_s.astype(np.float32),
            inv_nh=(1.0 / nh).astype(np.float32),
            r_fc=np.minimum(r_fc, float(_BIG)).astype(np.float32),
            fc_code=np.where(down, n_codes, n_codes + 1).astype(np.intp),
            bin_az=np.asarray(bin_az, dtype=np.float64),
            view=view,
        )

    # -- per frame --------------------------------------------------------------------------

    def _boxes(self, object_positions: ArrayLike | None, hidden: Sequence[int]) -> F64:
        """(N, 6) [xmin, zmin, xmax, zmax, ymin, ymax] of static boxes then objects."""
        n_obj = len(self.object_ids)
        pos = (
            self._obj_default
            if object_positions is None
            else np.asarray(object_positions, dtype=np.float64).reshape(-1, 3)
        )
        if pos.shape[0] != n_obj:
            raise ValueError(f"expected {n_obj} object positions, got {pos.shape[0]}")
        half = self._obj_size / 2
        obj = np.empty((n_obj, 6), dtype=np.float64)
        obj[:, 0] = pos[:, 0] - half[:, 0]
        obj[:, 1] = pos[:, 2] - half[:, 2]
        obj[:, 2] = pos[:, 0] + half[:, 0]
        obj[:, 3] = pos[:, 2] + half[:, 2]
        obj[:, 4] = pos[:, 1] - half[:, 1]
        obj[:, 5] = pos[:, 1] + half[:, 1]
        if len(hidden):
            obj[list(hidden)] = (0.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # empty: never hit
        return np.concatenate([self._static, obj], axis=0)

    def render(
        self,
        object_positions: ArrayLike | None,
        x: float,
        z: float,
        heading: float,
        horizon: float,
        *,
        hidden: Sequence[int] = (),
        depth: bool = True,
        instances: bool = True,
    ) -> Frame:
        """Render the view of an agent at (x, z) with heading and horizon in degrees.

        ``object_positions`` is (M, 3) centres of the scene's objects, in `Scene.objects` order
        (None: where the scene placed them). Indices in ``hidden`` are not drawn.
        """
        rays = self._rays_for(horizon)
        boxes = self._boxes(object_positions, hidden)
        cand_box, rin_t, rout_t, enter_t, exit_t, axis_t, count, m = self._candidates(
            boxes, rays.bin_az, rays.view, x, z, heading
        )
        best = rays.r_fc.copy()
        slot = np.full(best.shape, -1, dtype=np.intp)
        if m:
            q0 = rays.bin2 * (2 * m) + rays.down
            n_pix = best.shape[0]
            occupied = np.take(count, rays.bin2)
            for k in range(m):
                # Only the pixels whose bin has a k-th candidate: far fewer for the later slots.
                sel = None if k == 0 else np.flatnonzero(occupied > k)
                if sel is not None and sel.size > 0.6 * n_pix:
                    sel = None
                if sel is not None and sel.size == 0:
                    break
                q = q0 + 2 * k if sel is None else q0[sel] + 2 * k
                inv_s = rays.inv_s if sel is None else rays.inv_s[sel]
                cur = best if sel is None else best[sel]
                tent = np.maximum(np.take(rin_t, q), np.take(enter_t, q) * inv_s)
                texit = np.minimum(np.take(rout_t, q), np.take(exit_t, q) * inv_s)
                closer = tent <= texit
                closer &= tent < cur
                if sel is None:
                    np.copyto(best, tent, where=closer)
                    np.copyto(slot, k, where=closer)
                else:
                    idx = sel[closer]
                    best[idx] = tent[closer]
                    slot[idx] = k
        hit = slot >= 0
        if m:
            qb = rays.bin2 * (2 * m) + rays.down + 2 * np.maximum(slot, 0)
            box = np.take(cand_box, qb)
            side = np.take(rin_t, qb) >= best
            face = np.where(
                side, _SIDE_X + np.take(axis_t, qb), np.where(rays.down == 1, _TOP, _BOTTOM)
            )
            code = np.where(hit, box * 4 + face, rays.fc_code)
        else:
            box = np.zeros(best.shape, dtype=np.intp)
            code = rays.fc_code
        hh, ww = self.intrinsics.height, self.intrinsics.width
        rgb = np.take(self._lut, code, axis=0).reshape(hh, ww, 3)
        depth_img: F32 | None = None
        if depth:
            d = best * rays.inv_nh
            np.minimum(d, np.float32(FAR_M), out=d)
            depth_img = d.reshape(hh, ww)
        inst: I32 | None = None
        if instances:
            inst = np.where(hit, box, -1).astype(np.int32).reshape(hh, ww)
        return Frame(rgb=rgb, depth=depth_img, instance_ids=inst, ids=self.ids)

    @staticmethod
    def _in_view(
        boxes: F64, view: tuple[float, float, float], x: float, z: float, heading: float
    ) -> tuple[F64, NDArray[np.intp]]:
        """The boxes a ray can meet, and their indices: those overlapping the azimuth range of
        the far-reaching rays, plus those within the reach of the steep ones.

        Culling first keeps the (bins x boxes) slab test proportional to what is in view.
        """
        lo, hi, reach = view[0] - 0.01, view[1] + 0.01, view[2] + 0.05
        if hi - lo >= 2 * math.pi - 0.1:
            return boxes, np.arange(boxes.shape[0])
        cx = np.stack([boxes[:, 0], boxes[:, 2], boxes[:, 2], boxes[:, 0]], axis=1) - x
        cz = np.stack([boxes[:, 1], boxes[:, 1], boxes[:, 3], boxes[:, 3]], axis=1) - z
        mid = np.arctan2(cx.mean(axis=1), cz.mean(axis=1))
        rel = np.angle(np.exp(1j * (np.arctan2(cx, cz) - mid[:, None])))
        centre = np.angle(np.exp(1j * (mid - math.radians(heading))))
        b0 = centre + rel.min(axis=1)
        b1 = centre + rel.max(axis=1)
        gap_x = np.maximum(np.maximum(boxes[:, 0] - x, 0.0), x - boxes[:, 2])
        gap_z = np.maximum(np.maximum(boxes[:, 1] - z, 0.0), z - boxes[:, 3])
        near = gap_x * gap_x + gap_z * gap_z <= reach * reach
        hit = near.copy()
        for shift in (-2 * math.pi, 0.0, 2 * math.pi):
            hit |= (b0 + shift <= hi) & (b1 + shift >= lo)
        keep = np.flatnonzero(hit)
        return boxes[keep], keep

    def _candidates(
        self,
        boxes: F64,
        bin_az: F64,
        view: tuple[float, float, float],
        x: float,
        z: float,
        heading: float,
    ) -> tuple[I32, F32, F32, F32, F32, NDArray[np.intp], NDArray[np.intp], int]:
        """Per azimuth bin, the boxes a ray could meet before the nearest full-height wall.

        Returns flat lookup tables indexed by ``(bin * m + slot) * 2 + down``; empty slots can
        never be hit (entry _BIG, exit -_BIG).
        """
        boxes, keep = self._in_view(boxes, view, x, z, heading)
        theta = math.radians(heading) + bin_az
        dx = np.sin(theta)
        dz = np.cos(theta)
        dx = np.where(np.abs(dx) < 1e-12, 1e-12, dx)
        dz = np.where(np.abs(dz) < 1e-12, 1e-12, dz)
        idx, idz = (1.0 / dx)[:, None], (1.0 / dz)[:, None]
        tx1 = (boxes[None, :, 0] - x) * idx
        tx2 = (boxes[None, :, 2] - x) * idx
        tz1 = (boxes[None, :, 1] - z) * idz
        tz2 = (boxes[None, :, 3] - z) * idz
        txn = np.minimum(tx1, tx2)
        tzn = np.minimum(tz1, tz2)
        rin = np.maximum(txn, tzn)
        rout = np.minimum(np.maximum(tx1, tx2), np.maximum(tz1, tz2))
        valid = (rout > rin) & (rout > 0) & (boxes[None, :, 5] > boxes[None, :, 4])
        rin = np.maximum(rin, 0.0)
        key = np.where(valid, rin, np.inf)
        a = key.shape[0]
        rows = np.arange(a)
        walls = np.flatnonzero(self._full_height[keep])
        if walls.size:
            wk = key[:, walls]
            warg = walls[np.argmin(wk, axis=1)]
            r_wall = key[rows, warg]
            key[key > r_wall[:, None]] = np.inf
            has_wall = np.isfinite(r_wall)
            key[rows[has_wall], warg[has_wall]] = -1.0  # the wall itself is always kept
        seen = np.flatnonzero(np.isfinite(key).any(axis=0))
        count = int(np.isfinite(key[:, seen]).sum(axis=1).max()) if seen.size else 0
        m = min(self.max_candidates, count)
        if m == 0:
            e32 = np.zeros(0, dtype=np.float32)
            e_int = np.zeros(0, dtype=np.intp)
            return (np.zeros(0, dtype=np.int32), e32, e32, e32, e32, e_int, e_int, 0)
        sub = key[:, seen]
        if seen.size > m:
            part = np.argpartition(sub, m - 1, axis=1)[:, :m]
        else:
            part = np.broadcast_to(np.arange(seen.size), (a, seen.size))
        # Nearest first, so that a bin's occupied slots are 0 .. count - 1.
        part = np.take_along_axis(part, np.argsort(np.take_along_axis(sub, part, 1), 1), 1)
        cand = seen[part]  # (A, m) indices into the boxes in view
        ok = np.isfinite(np.take_along_axis(sub, part, axis=1))
        c_rin = np.where(ok, np.take_along_axis(rin, cand, axis=1), _BIG)
        c_rout = np.where(ok, np.take_along_axis(rout, cand, axis=1), -_BIG)
        c_axis = np.take_along_axis(tzn, cand, axis=1) > np.take_along_axis(txn, cand, axis=1)
        ya = boxes[cand, 4] - self.camera_height
        yb = boxes[cand, 5] - self.camera_height
        enter = np.stack([ya, yb], axis=2)  # rising rays enter at ymin, falling ones at ymax
        exit_ = np.stack([yb, ya], axis=2)
        two = (a, m, 2)
        return (
            np.broadcast_to(keep[cand][:, :, None], two).astype(np.int32).ravel(),
            np.broadcast_to(c_rin[:, :, None], two).astype(np.float32).ravel(),
            np.broadcast_to(c_rout[:, :, None], two).astype(np.float32).ravel(),
            enter.astype(np.float32).ravel(),
            exit_.astype(np.float32).ravel(),
            np.broadcast_to(c_axis[:, :, None], two).astype(np.intp).ravel(),
            ok.sum(axis=1).astype(np.intp),
            m,
        )


def _colour_table(types: Sequence[str]) -> U8:
    """(4 N + 2, 3) colours by surface code: per box its four face shades, then floor, ceiling."""
    shades = (SHADE_TOP, SHADE_BOTTOM, SHADE_SIDE_X, SHADE_SIDE_Z)  # order of the face codes
    rows = [shaded(type_rgb(t), f) for t in types for f in shades]
    rows += [type_rgb("Floor"), type_rgb("Ceiling")]
    return np.array(rows, dtype=np.uint8).reshape(-1, 3)


def reference_render(
    renderer: Renderer,
    object_positions: ArrayLike | None,
    x: float,
    z: float,
    heading: float,
    horizon: float,
    *,
    hidden: Sequence[int] = (),
) -> tuple[F64, I32]:
    """Slow, exact ray casting (a 3-D slab test per pixel and box): the fast path's yardstick.

    Returns (planar depth, instance ids) shaped (H, W).
    """
    intr = renderer.intrinsics
    pose = camera_pose(x, z, heading, horizon, renderer.camera_height)
    d = pixel_rays(intr, pose).reshape(-1, 3)
    o = pose.position
    boxes = renderer._boxes(object_positions, hidden)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t_floor = np.where(d[:, 1] < 0, -o[1] * inv[:, 1], np.inf)
        t_ceil = np.where(d[:, 1] > 0, (renderer.ceiling - o[1]) * inv[:, 1], np.inf)
        best = np.minimum(t_floor, t_ceil)
        ids = np.full(best.shape, -1, dtype=np.int32)
        lo_cols, hi_cols = (0, 4, 1), (2, 5, 3)  # x, y, z columns of each box row
        for n, b in enumerate(boxes):
            if b[5] <= b[4]:
                continue
            t_enter = np.zeros(best.shape)
            t_exit = np.full(best.shape, np.inf)
            for axis in range(3):
                t1 = (b[lo_cols[axis]] - o[axis]) * inv[:, axis]
                t2 = (b[hi_cols[axis]] - o[axis]) * inv[:, axis]
                inside = (o[axis] >= b[lo_cols[axis]]) & (o[axis] <= b[hi_cols[axis]])
                par = d[:, axis] == 0
                t_lo = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
                t_hi = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
                t_enter = np.maximum(t_enter, t_lo)
                t_exit = np.minimum(t_exit, t_hi)
            hit = (t_enter <= t_exit) & (t_enter < best)
            best = np.where(hit, t_enter, best)
            ids = np.where(hit, n, ids).astype(np.int32)
    depth = np.minimum(best, FAR_M)
    return depth.reshape(intr.height, intr.width), ids.reshape(intr.height, intr.width)


def median_render_ms(
    scene: SceneLayout | Scene,
    n: int = 50,
    *,
    width: int = 300,
    height: int = 300,
    horizons: Sequence[float] = (0.0, 30.0),
    seed: int = 0,
) -> dict[str, float]:
    """Median milliseconds per frame over ``n`` views (random poses inside the room's bounds).

    Keys: ``rgb_depth`` (RGB + depth) and ``rgb_depth_boxes`` (plus instance ids and
    `instance_boxes`), with ``frames`` and ``boxes`` for context. The per-horizon caches are
    warmed first, as they are in a long-running simulator.
    """
    renderer = Renderer(scene, width, height)
    rng = np.random.default_rng(seed)
    xmin, zmin, xmax, zmax = renderer.layout.bounds
    poses = [
        (
            float(rng.uniform(xmin + 0.3, xmax - 0.3)),
            float(rng.uniform(zmin + 0.3, zmax - 0.3)),
            float(rng.choice(np.arange(0.0, 360.0, 15.0))),
            float(horizons[i % len(horizons)]),
        )
        for i in range(n)
    ]
    for hz in horizons:
        renderer.render(None, poses[0][0], poses[0][1], 0.0, hz)
    plain: list[float] = []
    full: list[float] = []
    for px, pz, hd, hz in poses:
        t0 = time.perf_counter()
        renderer.render(None, px, pz, hd, hz, instances=False)
        t1 = time.perf_counter()
        instance_boxes(renderer.render(None, px, pz, hd, hz))
        t2 = time.perf_counter()
        plain.append((t1 - t0) * 1e3)
        full.append((t2 - t1) * 1e3)
    return {
        "rgb_depth": statistics.median(plain),
        "rgb_depth_boxes": statistics.median(full),
        "frames": float(n),
        "boxes": float(len(renderer.ids)),
    }


__all__ = [
    "FAR_M",
    "Frame",
    "Renderer",
    "instance_boxes",
    "median_render_ms",
    "reference_render",
]
