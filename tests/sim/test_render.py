"""The camera model and the ray-casting renderer, checked against geometry and a slow reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.sim.camera import Intrinsics, camera_pose, pixel_rays, project, unproject
from services.sim.palette import (
    FLOOR_RGB,
    SHADE_SIDE_Z,
    WALL_RGB,
    shaded,
    type_rgb,
)
from services.sim.render import (
    FAR_M,
    Frame,
    Renderer,
    instance_boxes,
    median_render_ms,
    reference_render,
)
from services.sim.scene import CAMERA_HEIGHT_M, Box, PlacedObject, Scene, SceneLayout

W, D, C = 6.0, 8.0, 2.6


def _walls() -> list[Box]:
    t = 0.1
    return [
        Box("Wall|n", "Wall", 0, D, W, D + t, 0, C, 1.0),
        Box("Wall|s", "Wall", 0, -t, W, 0, 0, C, 1.0),
        Box("Wall|w", "Wall", -t, 0, 0, D, 0, C, 1.0),
        Box("Wall|e", "Wall", W, 0, W + t, D, 0, C, 1.0),
    ]


def empty_room() -> SceneLayout:
    return SceneLayout("Empty", "LivingRoom", (0, 0, W, D), C, tuple(_walls()))


def cluttered_room(seed: int = 0, n_furniture: int = 28, n_objects: int = 10) -> Scene:
    """About 40 boxes: walls, furniture (one wall shelf in nine) and apples on top of them."""
    rng = np.random.default_rng(seed)
    boxes = _walls()
    types = ["Table", "Chair", "Sofa", "Shelf", "Fridge", "CounterTop", "Bed"]
    for i in range(n_furniture):
        sx, sz = rng.uniform(0.3, 1.2, 2)
        x0, z0 = rng.uniform(0.1, W - sx - 0.1), rng.uniform(0.1, D - sz - 0.1)
        y0 = 1.5 if i % 9 == 0 else 0.0
        ty = types[i % len(types)]
        boxes.append(
            Box(
                f"{ty}|{i}", ty, x0, z0, x0 + sx, z0 + sz, y0, y0 + rng.uniform(0.4, 2.0), 0.5, True
            )
        )
    objs = []
    for j in range(n_objects):
        b = boxes[4 + j]
        size = (0.12, 0.15, 0.12)
        cx, cz = (b.xmin + b.xmax) / 2, (b.zmin + b.zmax) / 2
        objs.append(PlacedObject(f"Apple|{j}", "Apple", cx, b.ymax + 0.075, cz, size, b.object_id))
    return Scene(
        SceneLayout("Clutter", "Kitchen", (0, 0, W, D), C, tuple(boxes)), seed, tuple(objs)
    )


def table_scene() -> Scene:
    """An empty room with a table 1.5 m ahead of (3, 1) and an apple on it."""
    table = Box("Table|1", "DiningTable", 2.6, 2.5, 3.4, 3.3, 0.0, 0.75, 0.5, receptacle=True)
    apple = PlacedObject("Apple|1", "Apple", 3.0, 0.83, 2.6, (0.16, 0.16, 0.16), "Table|1")
    layout = SceneLayout("Table", "Kitchen", (0, 0, W, D), C, (*_walls(), table))
    return Scene(layout, 0, (apple,))


# -- camera ---------------------------------------------------------------------------------


def test_intrinsics_follow_ai2thor_vertical_fov() -> None:
    k = Intrinsics.from_vfov(300, 300, 90.0)
    assert (k.fx, k.fy, k.cx, k.cy) == pytest.approx((150.0, 150.0, 150.0, 150.0))
    assert k.hfov_deg == pytest.approx(90.0)
    # RoboTHOR: vertical 63.45 deg at 640x480 is a horizontal fov of 79 deg.
    wide = Intrinsics.from_vfov(640, 480, 63.453048374758716)
    assert wide.hfov_deg == pytest.approx(79.0, abs=1e-6)
    assert wide.fx == wide.fy == pytest.approx(240 / math.tan(math.radians(63.453048374758716) / 2))


def test_pose_axes_match_unity_conventions() -> None:
    ahead = camera_pose(0, 0, 0, 0, 1.5).rotation[:, 2]
    assert ahead == pytest.approx([0, 0, 1])
    east = camera_pose(0, 0, 90, 0, 1.5).rotation[:, 2]
    assert east == pytest.approx([1, 0, 0], abs=1e-12)
    down = camera_pose(0, 0, 0, 30, 1.5).rotation[:, 2]
    assert down[1] == pytest.approx(-0.5)  # horizon > 0 looks down
    r = camera_pose(1, 2, 37, -20, 1.5).rotation
    assert r.T @ r == pytest.approx(np.eye(3))
    # Unity's world (x right, y up, z forward) is left-handed, the camera frame (x right, y down,
    # z forward) right-handed: the map between them is orthogonal with determinant -1.
    assert np.linalg.det(r) == pytest.approx(-1.0)


def test_project_unproject_round_trip() -> None:
    rng = np.random.default_rng(7)
    k = Intrinsics.from_vfov(300, 300, 90.0)
    for _ in range(20):
        x, z = rng.uniform(0, 5, 2)
        pose = camera_pose(x, z, rng.uniform(0, 360), rng.uniform(-30, 60), 1.5)
        cam = np.stack([rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50), rng.uniform(0.2, 8, 50)], 1)
        world = cam @ pose.rotation.T + pose.position
        u, v, d = project(world, k, pose)
        assert d == pytest.approx(cam[:, 2])
        back = unproject(u, v, d, k, pose)
        assert np.abs(back - world).max() < 1e-9


def test_pixel_rays_scale_to_planar_depth() -> None:
    k = Intrinsics.from_vfov(300, 300, 90.0)
    pose = camera_pose(1, 1, 20, 15, 1.5)
    rays = pixel_rays(k, pose)
    pts = pose.position + 3.0 * rays[[0, 150, 299], [0, 40, 299]]
    u, v, d = project(pts, k, pose)
    assert d == pytest.approx([3.0, 3.0, 3.0])
    assert u == pytest.approx([0.5, 40.5, 299.5])
    assert v == pytest.approx([0.5, 150.5, 299.5])


# -- renderer -------------------------------------------------------------------------------


def test_wall_straight_ahead_has_its_depth_and_colour() -> None:
    r = Renderer(empty_room())
    f = r.render(None, 3.0, D - 2.0, 0.0, 0.0)
    assert f.depth is not None and f.instance_ids is not None
    centre = (slice(149, 151), slice(149, 151))
    assert np.abs(f.depth[centre] - 2.0).max() < 0.01
    # A fronto-parallel wall is at the same planar depth everywhere it is seen.
    wall_n = f.ids.index("Wall|n")
    on_wall = f.instance_ids == wall_n
    assert on_wall.mean() > 0.3
    assert np.abs(f.depth[on_wall] - 2.0).max() < 0.01
    assert tuple(f.rgb[150, 150]) == shaded(WALL_RGB, SHADE_SIDE_Z)


def test_object_ahead_appears_in_instance_boxes() -> None:
    r = Renderer(table_scene())
    f = r.render(None, 3.0, 1.0, 0.0, 30.0)
    boxes = instance_boxes(f)
    assert "Apple|1" in boxes and "Table|1" in boxes
    x1, y1, x2, y2 = boxes["Apple|1"]
    # The apple's centre projects to the pixel the camera model predicts.
    k = r.intrinsics
    u, v, d = project([3.0, 0.83, 2.6], k, camera_pose(3.0, 1.0, 0.0, 30.0))
    assert x1 <= u <= x2 + 1 and y1 <= v <= y2 + 1
    assert abs((x1 + x2 + 1) / 2 - 150) < 2  # straight ahead
    assert 0.5 * 0.16 * k.fx / d < x2 - x1 + 1 < 1.5 * 0.16 * k.fx / d
    assert f.detections == boxes  # cached, same answer


def test_moved_and_hidden_objects() -> None:
    r = Renderer(table_scene())
    before = r.render(None, 3.0, 1.0, 0.0, 30.0)
    moved = r.render([[4.5, 0.08, 2.0]], 3.0, 1.0, 0.0, 30.0)
    hidden = r.render(None, 3.0, 1.0, 0.0, 30.0, hidden=[0])
    apple = before.ids.index("Apple|1")
    assert before.instance_ids is not None
    assert int(np.count_nonzero(before.instance_ids == apple)) > 50
    assert "Apple|1" in instance_boxes(moved)
    assert instance_boxes(moved)["Apple|1"][0] > instance_boxes(before)["Apple|1"][2]
    assert "Apple|1" not in instance_boxes(hidden)
    with pytest.raises(ValueError, match="object positions"):
        r.render(np.zeros((2, 3)), 3.0, 1.0, 0.0, 0.0)


def test_looking_down_sees_floor_at_the_bottom() -> None:
    r = Renderer(empty_room())
    f = r.render(None, 3.0, 4.0, 0.0, 60.0)
    assert f.instance_ids is not None and f.depth is not None
    assert (f.instance_ids[-60:] == -1).all()
    assert (f.rgb[-60:] == np.array(FLOOR_RGB, dtype=np.uint8)).all()
    # Bottom-centre pixel: the ray at 60 + atan(149.5/150) below the horizon meets the floor.
    k = r.intrinsics
    u, v = 150.5, 299.5
    pose = camera_pose(3.0, 4.0, 0.0, 60.0)
    d = f.depth[299, 150]
    assert unproject(u, v, d, k, pose)[1] == pytest.approx(0.0, abs=1e-4)


def test_frame_formats() -> None:
    f = Renderer(cluttered_room()).render(None, 3.0, 4.0, 45.0, 0.0)
    assert f.rgb.shape == (300, 300, 3) and f.rgb.dtype == np.uint8
    assert f.depth is not None and f.depth.dtype == np.float32 and f.depth.shape == (300, 300)
    assert f.instance_ids is not None and f.instance_ids.dtype == np.int32
    assert f.instance_ids.max() < len(f.ids)
    assert float(f.depth.min()) > 0 and float(f.depth.max()) <= FAR_M
    lean = Renderer(empty_room(), 64, 48).render(None, 3, 4, 0, 0, depth=False, instances=False)
    assert lean.rgb.shape == (48, 64, 3) and lean.depth is None and lean.instance_ids is None
    with pytest.raises(ValueError, match="instances"):
        instance_boxes(lean)


@pytest.mark.parametrize("seed", [0, 1])
def test_fast_renderer_agrees_with_slow_reference(seed: int) -> None:
    scene = cluttered_room(seed)
    r = Renderer(scene)
    rng = np.random.default_rng(100 + seed)
    for horizon in (-30.0, 0.0, 15.0, 30.0, 60.0):
        x, z = rng.uniform(0.4, W - 0.4), rng.uniform(0.4, D - 0.4)
        heading = float(rng.uniform(0, 360))
        f = r.render(None, x, z, heading, horizon)
        assert f.depth is not None and f.instance_ids is not None
        depth, ids = reference_render(r, None, x, z, heading, horizon)
        close = np.abs(f.depth - depth) <= 0.01 + 0.005 * depth
        assert close.mean() >= 0.99, (horizon, close.mean())
        assert (f.instance_ids == ids).mean() >= 0.98, horizon


def test_rendering_is_deterministic() -> None:
    scene = cluttered_room(3)
    a = Renderer(scene).render(None, 2.0, 3.0, 75.0, 15.0)
    b = Renderer(scene).render(None, 2.0, 3.0, 75.0, 15.0)
    assert np.array_equal(a.rgb, b.rgb)
    assert a.depth is not None and b.depth is not None
    assert np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.instance_ids, b.instance_ids)  # type: ignore[arg-type]


def test_palette_is_stable_and_structure_is_distinct() -> None:
    assert type_rgb("Apple") == type_rgb("Apple")
    assert type_rgb("Apple") != type_rgb("Mug")
    structure = {type_rgb("Wall"), type_rgb("Floor"), type_rgb("Ceiling")}
    assert len(structure) == 3


def test_instance_boxes_use_ai2thor_convention() -> None:
    ids = np.full((6, 8), -1, dtype=np.int32)
    ids[1:3, 2:5] = 0  # rows 1-2, columns 2-4
    ids[5, 7] = 1
    f = Frame(np.zeros((6, 8, 3), np.uint8), None, ids, ["A", "B", "C"])
    assert instance_boxes(f) == {"A": (2, 1, 4, 2), "B": (7, 5, 7, 5)}


def test_median_render_ms_reports_both_modes() -> None:
    out = median_render_ms(cluttered_room(), n=3)
    assert set(out) >= {"rgb_depth", "rgb_depth_boxes"}
    assert out["rgb_depth"] > 0 and out["boxes"] == 42
    assert CAMERA_HEIGHT_M > 1.0
