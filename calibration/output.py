"""Calibration outputs: a scenario YAML fragment placing the camera at the calibrated pose, and
a report (reprojection error, per-pose residuals) as a plain dict for JSON."""


import copy
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.sensors import CameraConfig

from calibration.extrinsics import ExtrinsicsResult
from calibration.hand_eye import HandEyeResult
from calibration.poses import pose_error

__all__ = ["camera_scenario_fragment", "extrinsics_report", "hand_eye_report", "pose_dict"]


@dataclass
class _CamerasFragment:
    cameras: dict[str, CameraConfig] = field(default_factory=dict)


def camera_scenario_fragment(camera: CameraConfig, X_WC: RigidTransform) -> str:
    """YAML for a scenario's ``cameras`` map: ``camera`` (all its other settings kept) with
    ``X_PB`` = the calibrated optical-frame pose in ``world`` [m, deg]. Loadable by
    ``station.scenario.load_scenario(data=...)``; the D435 body model's weld (visual only) is not
    moved."""
    calibrated = copy.deepcopy(camera)
    pose = Transform(X_WC)
    pose.base_frame = "world"
    calibrated.X_PB = pose
    header = ("# Camera pose from calibration (apps/calibrate_camera.py): X_WC of the colour "
              "optical frame (+z forward, +x right, +y down) in world [m, deg].\n")
    return header + yaml_dump_typed(_CamerasFragment({camera.name: calibrated}))


def pose_dict(X: RigidTransform) -> dict:
    """{translation [m], rpy_deg [deg]} of a pose."""
    return {"translation": X.translation().round(6).tolist(),
            "rpy_deg": np.degrees(RollPitchYaw(X.rotation()).vector()).round(4).tolist()}


def _comparison(X: RigidTransform, X_reference: RigidTransform | None) -> dict:
    if X_reference is None:
        return {}
    distance, angle = pose_error(X, X_reference)
    return {"reference_X_WC": pose_dict(X_reference), "error_to_reference_mm": distance * 1e3,
            "error_to_reference_deg": float(np.degrees(angle))}


def hand_eye_report(result: HandEyeResult, X_WA: RigidTransform = RigidTransform(),
                    X_WC_reference: RigidTransform | None = None) -> dict:
    """Report of an eye-to-hand calibration; ``X_WA`` robot base in world, ``X_WC_reference``
    an optional prior/ground truth to compare with."""
    X_WC = X_WA @ result.X_AC
    per_pose = [{"pose": k, "translation_mm": r.translation * 1e3,
                 "rotation_deg": float(np.degrees(r.rotation)), "rms_px": r.rms_px}
                for k, r in enumerate(result.residuals)]
    return {"method": "eye_to_hand", "success": result.success, "status": result.status,
            "n_poses": result.n_poses, "reprojection_rms_px": result.rms_px,
            "X_WC": pose_dict(X_WC), "X_GB": pose_dict(result.X_GB), "per_pose": per_pose,
            **_comparison(X_WC, X_WC_reference)}


def extrinsics_report(result: ExtrinsicsResult,
                      X_WC_reference: RigidTransform | None = None) -> dict:
    """Report of a board-at-known-pose calibration."""
    report = {"method": "board_at_known_pose", "success": result.success,
              "status": result.status, "reprojection_rms_px": result.reprojection_error_px,
              "n_corners": result.board.n_corners}
    if result.X_WC is not None:
        report["X_WC"] = pose_dict(result.X_WC)
        report.update(_comparison(result.X_WC, X_WC_reference))
    return report
