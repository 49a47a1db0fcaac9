"""Detector post-processing and 3-D lifting against hand-computed answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.common.schemas.base import AgentPose

torch = pytest.importorskip("torch", reason="needs the inference extra (torch)")

from services.inference.detection import (  # noqa: E402
    batched_nms,
    box_iou,
    camera_intrinsics,
    lift,
    nms,
    postprocess,
    to_detections,
)
from services.sim.camera import Intrinsics, camera_pose, project  # noqa: E402

pytestmark = pytest.mark.inference


def test_iou_and_nms_known_answers() -> None:
    boxes = torch.tensor([[0, 0, 10, 10], [1, 0, 11, 10], [20, 20, 30, 30]], dtype=torch.float32)
    iou = box_iou(boxes, boxes)
    assert float(iou[0, 1]) == pytest.approx(90 / 110)
    assert float(iou[0, 2]) == 0.0
    scores = torch.tensor([0.6, 0.9, 0.7])
    assert nms(boxes, scores, 0.7).tolist() == [1, 2]  # IoU 0.82 > 0.7: box 0 suppressed
    assert nms(boxes, scores, 0.85).tolist() == [1, 2, 0]
    # Same boxes, different classes: class-wise NMS keeps both.
    assert sorted(batched_nms(boxes, scores, torch.tensor([0, 1, 0]), 0.7).tolist()) == [0, 1, 2]


def test_postprocess_thresholds_converts_boxes_to_pixels_and_suppresses() -> None:
    num_classes = 15
    logits = torch.full((4, num_classes + 1), -10.0)
    logits[0, 3] = 10.0  # confident class 3
    logits[1, 3] = 9.0  # duplicate of query 0, lower score
    logits[2, 5] = 10.0  # another class
    logits[3, -1] = 10.0  # "no object"
    boxes = torch.tensor(
        [[0.5, 0.5, 0.2, 0.4], [0.5, 0.5, 0.2, 0.4], [0.25, 0.25, 0.1, 0.1], [0.5, 0.5, 1, 1]]
    )
    raw = postprocess(logits, boxes, image_size=(200, 100), threshold=0.5)
    assert raw.labels.tolist() == [3, 5]
    assert raw.boxes[0].tolist() == pytest.approx([40.0, 60.0, 60.0, 140.0])
    assert raw.boxes[1].tolist() == pytest.approx([20.0, 40.0, 30.0, 60.0])
    assert all(s > 0.99 for s in raw.scores.tolist())
    dets = to_detections(raw, {3: "Apple", 5: "Book"}, None, None, None)
    assert [d.object_type for d in dets] == ["Apple", "Book"] and dets[0].position is None


def test_intrinsics_from_vertical_fov() -> None:
    intr = camera_intrinsics(300, 200, 90.0, None)
    assert intr.fy == pytest.approx(100.0) and intr.fx == intr.fy
    assert (intr.cx, intr.cy) == (150.0, 100.0)


@pytest.mark.parametrize(("heading", "horizon"), [(0.0, 0.0), (90.0, 0.0), (225.0, 30.0)])
def test_lift_recovers_a_known_point_from_a_synthetic_depth_image(
    heading: float, horizon: float
) -> None:
    w, h, fov = 300, 300, 90.0
    pose = AgentPose.model_validate(
        {"position": {"x": 1.0, "y": 0.9, "z": 2.0}, "rotation": heading, "horizon": horizon}
    )
    cam = camera_pose(1.0, 2.0, heading, horizon)
    forward = cam.rotation[:, 2]
    right = cam.rotation[:, 0]
    target = cam.position + 2.5 * forward + 0.4 * right  # 2.5 m ahead, 0.4 m to the right
    intr = Intrinsics.from_vfov(w, h, fov)
    u, v, d = project(target, intr, cam)
    assert float(d) == pytest.approx(2.5)
    # A 20x20 box centred on the point, filled with its planar depth; background far away.
    depth = np.full((h, w), 9.0, dtype=np.float32)
    x1, y1 = float(u) - 10, float(v) - 10
    depth[int(y1) + 2 : int(y1) + 18, int(x1) + 2 : int(x1) + 18] = float(d)
    pos = lift((x1, y1, x1 + 20, y1 + 20), depth, intr, pose)
    assert pos is not None
    assert [pos.x, pos.y, pos.z] == pytest.approx(list(target), abs=1e-4)


def test_lift_hand_computed_case() -> None:
    """Heading 0, level camera: a box centred at column 225 of a 300-px, 90-deg image lies
    at x = depth * (225 - 150) / 150 to the right, depth ahead along +z."""
    intr = Intrinsics.from_vfov(300, 300, 90.0)
    pose = AgentPose.model_validate({"position": {"x": 0.0, "z": 0.0}})
    depth = np.full((300, 300), 2.0, dtype=np.float32)
    pos = lift((215.0, 140.0, 235.0, 160.0), depth, intr, pose)
    assert pos is not None
    assert pos.x == pytest.approx(1.0) and pos.z == pytest.approx(2.0)
    assert math.isclose(pos.y, camera_pose(0, 0, 0, 0).position[1], abs_tol=1e-6)


def test_lift_without_valid_depth_gives_none() -> None:
    intr = Intrinsics.from_vfov(50, 50, 90.0)
    pose = AgentPose.model_validate({"position": {"x": 0.0, "z": 0.0}})
    depth = np.zeros((50, 50), dtype=np.float32)
    assert lift((10.0, 10.0, 20.0, 20.0), depth, intr, pose) is None
