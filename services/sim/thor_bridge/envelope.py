"""What Unity puts around one agent's metadata: the multi-agent envelope, errorCodes, images."""

from __future__ import annotations

from typing import Any, Final

import numpy as np

from services.sim.dynamics import Outcome
from services.sim.event import Event
from services.sim.thor_bridge.protocol import FieldType
from services.sim.world import StepReport

# The errorCodes for which ai2thor's Controller.step raises ValueError (controller.py, step).
INVALID_ACTION: Final = "InvalidAction"
MISSING_ARGUMENTS: Final = "MissingArguments"
INVALID_ARGUMENT: Final = "InvalidArgument"

# Unity's ServerActionErrorCode for the kernel's failures; everything else is "Undefined",
# which is also what Unity reports beside a success.
_OUTCOME_CODES: Final[dict[Outcome, str]] = {
    Outcome.NOT_PICKUPABLE: "ObjectNotPickupable",
    Outcome.HANDS_FULL: "InventoryFull",
    Outcome.NOT_VISIBLE: "ObjectNotVisible",
    Outcome.NOTHING_HELD: "ObjectNotInInventory",
}

# Unity's default clipping planes; depth is sent in metres, so they only matter to callers
# that ask ai2thor for DepthFormat.Normalized.
CAMERA_NEAR_M: Final = 0.1
CAMERA_FAR_M: Final = 20.0


def error_code(action: str, success: bool, report: StepReport | None) -> str:
    if success or report is None:
        return "Undefined"
    if report.outcome is Outcome.HORIZON_LIMIT:
        return "LookUpCantExceedMax" if action == "LookUp" else "LookDownCantExceedMin"
    return _OUTCOME_CODES.get(report.outcome, "Undefined")


def foresight_extension(report: StepReport | None) -> dict[str, Any] | None:
    """The kernel's own account of a step, which Unity's metadata has no field for.

    The ai2thor backend uses it to build exactly the embedded backend's Trajectory; against
    real Unity the key is absent and the backend falls back to the standard fields.
    """
    if report is None:
        return None
    return {
        "outcome": report.outcome.name,
        "severity": report.severity,
        "blockerId": report.blocker_id,
        "grasped": report.grasped,
        "dropped": report.dropped,
    }


def agent_metadata(
    base: dict[str, Any],
    *,
    action: str,
    success: bool,
    error: str,
    code: str,
    action_return: Any,
    object_filter: frozenset[str] | None,
    extension: dict[str, Any] | None,
) -> dict[str, Any]:
    md = dict(base)
    if object_filter is not None:
        md["objects"] = [o for o in md["objects"] if o["objectId"] in object_filter]
    md.update(
        # Unity names its scenes FloorPlanN_physics (ai2thor's Controller.normalize_scene).
        sceneName=f"{md['sceneName']}_physics",
        lastAction=action,
        lastActionSuccess=success,
        errorMessage=error,
        errorCode=code,
        actionReturn=action_return,
        thirdPartyCameras=[],
        depthFormat="Meters",
        colors=[],
        foresight=extension,
    )
    return md


def envelope(agent: dict[str, Any], sequence_id: int) -> dict[str, Any]:
    """ai2thor's MultiAgentMetadata with one agent; Python checks that sequenceId is echoed."""
    return {
        "agents": [agent],
        "sequenceId": sequence_id,
        "activeAgentId": 0,
        "thirdPartyCameras": [],
    }


def image_fields(event: Event, depth: bool) -> list[tuple[FieldType, bytes]]:
    """RGB (and depth) as Unity sends them: bottom row first (ai2thor flips them back)."""
    frame = event.frame
    if frame is None:
        return []
    fields = [(FieldType.RGB_IMAGE, np.ascontiguousarray(frame[::-1], dtype=np.uint8).tobytes())]
    d = event.depth_frame if depth else None
    if d is not None:
        fields.append(
            (FieldType.DEPTH_IMAGE, np.ascontiguousarray(d[::-1], dtype=np.float32).tobytes())
        )
    return fields
