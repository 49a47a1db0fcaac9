"""The pinhole camera of AI2-THOR: intrinsics from the vertical field of view, poses, rays.

Conventions, chosen to match ai2thor so that a detector trained or tested on either simulator
lifts boxes to the same 3-D points:

- ``fieldOfView`` is Unity's *vertical* field of view: ``fy = (H/2) / tan(vfov/2)``, ``fx = fy``
  (square pixels), principal point ``(W/2, H/2)``.
- Image coordinates are continuous: pixel ``(row i, column j)`` covers ``[j, j+1) x [i, i+1)``
  and its centre is ``(u, v) = (j + 0.5, i + 0.5)``, as in allenact's unprojection.
- Camera frame: x right, y down, z forward (so ``u = fx x/z + cx``, ``v = fy y/z + cy``).
- World frame (Unity): x right, z forward, y up. Heading 0 faces +z and grows clockwise (90 faces
  +x); horizon > 0 tilts the camera down.
- Depth is planar z-depth (ai2thor's ``depth_frame``): the world point of a pixel is
  ``origin + depth * R @ (x, y, 1)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from services.sim.scene import CAMERA_HEIGHT_M

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """Pinhole intrinsics in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_vfov(cls, width: int, height: int, vfov_deg: float) -> Intrinsics:
        """ai2thor's camera: ``fieldOfView`` is vertical, pixels are square."""
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        if not 0.0 < vfov_deg < 180.0:
            raise ValueError(f"vertical field of view must be in (0, 180) degrees, got {vfov_deg}")
        fy = (height / 2) / math.tan(math.radians(vfov_deg) / 2)
        return cls(fx=fy, fy=fy, cx=width / 2, cy=height / 2, width=width, height=height)

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.height / 2 / self.fy))

    @property
    def hfov_deg(self) -> float:
        """``2 atan(tan(vfov/2) W/H)``: wider than vfov for landscape frames."""
        return math.degrees(2 * math.atan(self.width / 2 / self.fx))

    @property
    def matrix(self) -> FloatArray:
        """The 3x3 K matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, slots=True)
class CameraPose:
    """World-from-camera transform: ``world = rotation @ cam + position``."""

    rotation: FloatArray  # (3, 3); columns are the camera's right, down, forward in the world
    position: FloatArray  # (3,)


def camera_pose(
    x: float,
    z: float,
    heading_deg: float,
    horizon_deg: float,
    height: float = CAMERA_HEIGHT_M,
) -> CameraPose:
    """The camera of an agent at (x, z) with the given heading and horizon (down positive)."""
    h = math.radians(heading_deg)
    p = math.radians(horizon_deg)
    sh, ch, sp, cp = math.sin(h), math.cos(h), math.sin(p), math.cos(p)
    right = (ch, 0.0, -sh)
    down = (-sh * sp, -cp, -ch * sp)
    forward = (sh * cp, -sp, ch * cp)
    rotation = np.array([right, down, forward], dtype=np.float64).T
    return CameraPose(rotation=rotation, position=np.array([x, height, z], dtype=np.float64))


def pixel_directions(intrinsics: Intrinsics) -> FloatArray:
    """(H, W, 3) camera-frame rays ``(x, y, 1)`` through the pixel centres."""
    u = np.arange(intrinsics.width, dtype=np.float64) + 0.5
    v = np.arange(intrinsics.height, dtype=np.float64) + 0.5
    xs = (u - intrinsics.cx) / intrinsics.fx
    ys = (v - intrinsics.cy) / intrinsics.fy
    out = np.empty((intrinsics.height, intrinsics.width, 3), dtype=np.float64)
    out[:, :, 0] = xs[None, :]
    out[:, :, 1] = ys[:, None]
    out[:, :, 2] = 1.0
    return out


def pixel_rays(intrinsics: Intrinsics, pose: CameraPose) -> FloatArray:
    """(H, W, 3) world-frame ray directions, scaled so that the ray parameter is planar depth.

    They are deliberately not normalised: ``pose.position + depth * ray`` is the pixel's point.
    """
    return pixel_directions(intrinsics) @ pose.rotation.T


def project(
    points: ArrayLike, intrinsics: Intrinsics, pose: CameraPose
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """World points (..., 3) -> continuous image coordinates (u, v) and planar depth.

    Points behind the camera get depth <= 0; their (u, v) are meaningless.
    """
    pts = np.asarray(points, dtype=np.float64)
    cam = (pts - pose.position) @ pose.rotation  # R^T (p - t), row-vector form
    depth = cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsics.fx * cam[..., 0] / depth + intrinsics.cx
        v = intrinsics.fy * cam[..., 1] / depth + intrinsics.cy
    return u, v, depth


def unproject(
    u: ArrayLike, v: ArrayLike, depth: ArrayLike, intrinsics: Intrinsics, pose: CameraPose
) -> FloatArray:
    """Continuous image coordinates and planar depth (metres) -> world xyz, shape (..., 3).

    The exact inverse of `project`. For an integer pixel (row i, column j) pass
    ``u = j + 0.5, v = i + 0.5``; for a detection box ``(x1, y1, x2, y2)`` in ai2thor's
    inclusive pixel convention the centre is ``u = (x1 + x2 + 1) / 2``, ``v = (y1 + y2 + 1) / 2``.
    """
    uu, vv, dd = np.broadcast_arrays(
        np.asarray(u, dtype=np.float64),
        np.asarray(v, dtype=np.float64),
        np.asarray(depth, dtype=np.float64),
    )
    cam = np.stack(
        [(uu - intrinsics.cx) / intrinsics.fx * dd, (vv - intrinsics.cy) / intrinsics.fy * dd, dd],
        axis=-1,
    )
    return np.asarray(cam @ pose.rotation.T + pose.position)
