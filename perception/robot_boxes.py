"""World-frame boxes around the robot's links at their current pose, for
``SegmentationConfig.exclusion_boxes``.

Works wherever a ``MultibodyPlant`` with the robot's model is posed at the measured joint
positions (the twin or the hardware interface's internal plant): each geometry's oriented
bounding box from ``QueryObject.ComputeObbInWorld``, inflated by ``margin``.
"""

from __future__ import annotations

import logging

import numpy as np

from cell.barrett import HAND_MODEL
from cell.panda import PANDA_MODEL
from perception.config import OrientedBox
from perception.errors import PerceptionConfigError

__all__ = ["DEFAULT_ROBOT_INSTANCES", "ROBOT_BOX_MARGIN", "robot_exclusion_boxes"]

_log = logging.getLogger(__name__)

DEFAULT_ROBOT_INSTANCES = (PANDA_MODEL, HAND_MODEL)
"""Model instances of the arm and the hand in the station's plant (``Scenario.model_drivers``)."""

ROBOT_BOX_MARGIN = 0.01
"""[m] inflation of every link box: collision geometry vs rendered mesh, joint-reading and
calibration error."""


def _instances(plant, names):
    from pydrake.multibody.tree import ModelInstanceIndex

    missing = [n for n in names if not plant.HasModelInstanceNamed(n)]
    if missing:
        valid = [plant.GetModelInstanceName(ModelInstanceIndex(i))
                 for i in range(plant.num_model_instances())]
        raise PerceptionConfigError(f"robot model instances {missing} are not in the plant; "
                                    f"valid: {', '.join(valid)}")
    return [plant.GetModelInstanceByName(n) for n in names]


def robot_exclusion_boxes(plant, query_object, instance_names=DEFAULT_ROBOT_INSTANCES,
                          margin: float = ROBOT_BOX_MARGIN) -> tuple[OrientedBox, ...]:
    """One :class:`OrientedBox` per collision geometry of the bodies of ``instance_names``,
    at the poses of ``query_object`` (``SceneGraph``'s query port evaluated in a context whose
    plant positions are the robot's), each half extent grown by ``margin`` [m]."""
    if margin < 0.0:
        raise PerceptionConfigError(f"margin must be >= 0 m, got {margin}")
    inspector = query_object.inspector()
    boxes = []
    for instance in _instances(plant, instance_names):
        for body_index in plant.GetBodyIndices(instance):
            for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
                obb = query_object.ComputeObbInWorld(geometry)
                if obb is None:
                    _log.debug("no OBB for %s", inspector.GetName(geometry))
                    continue
                boxes.append(OrientedBox(obb.pose().GetAsMatrix4(),
                                         np.asarray(obb.half_width()) + margin,
                                         inspector.GetName(geometry)))
    return tuple(boxes)
