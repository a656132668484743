"""Configuration and result types of the differentiable Barrett kinematics."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from cell.barrett import GRASP_JOINTS, HAND_BASE_LINK, HAND_FRAME

FINGER_PARTS = ("knuckle", "proximal", "distal")


@dataclass(frozen=True)
class HandKinematicsConfig:
    """Settings of :class:`BarrettKinematics`; names refer to elements of the hand's SDF.

    point_spacing [m]: largest side of the surface cell one sample point represents.
    q_joints: the SDF joints driven by q = [spread, prox1, prox2, prox3, dist1, dist2, dist3]
        (the grasp order, ``cell.barrett.GRASP_JOINTS``). Every other non-fixed joint must
        ``drake:mimic`` one of them; the mimic elements of the q joints themselves are ignored
        by ``forward`` (the distal joints are independent inputs) and used only by
        ``coupled_joints``.
    hand_frame: the frame H whose pose X_OH is the input; must be attached to the root link.
    tip_frames: frames reported as fingertips, finger 1..3.
    finger_links: (knuckle, proximal, distal) link names of finger 1..3.
    palm_link / palm_face_normal: the palm face whose outward normal, in H, is this unit vector
        is marked by ``palm_mask`` (the face touching the object).
    pad_links / pad_normal: faces of these links whose outward normal, in the link frame, is this
        unit vector are marked by ``pad_mask`` (the inner finger side).
    normal_tolerance [1]: a face matches a normal when 1 - cos(angle) <= this.
    clamp_joints: if True ``forward`` clamps q to the joint limits first (zero gradient outside
        the limits); default False: q is used as given, see ``BarrettKinematics``.
    check_inputs: validate shapes and finiteness in ``forward`` (one host sync per call).
    """

    point_spacing: float = 0.004
    q_joints: tuple[str, ...] = GRASP_JOINTS
    hand_frame: str = HAND_FRAME
    tip_frames: tuple[str, ...] = ("bh_finger_1_tip", "bh_finger_2_tip", "bh_finger_3_tip")
    finger_links: tuple[tuple[str, str, str], ...] = tuple(
        (f"bh_finger_{k}1_link", f"bh_finger_{k}2_link", f"bh_finger_{k}3_link") for k in (1, 2, 3))
    palm_link: str = HAND_BASE_LINK
    palm_face_normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    pad_links: tuple[str, ...] = tuple(
        f"bh_finger_{k}{s}_link" for k in (1, 2, 3) for s in (2, 3))
    pad_normal: tuple[float, float, float] = (0.0, 1.0, 0.0)
    normal_tolerance: float = 1e-6
    clamp_joints: bool = False
    check_inputs: bool = True


@dataclass(frozen=True)
class HandKinematicsResult:
    """Output of ``BarrettKinematics.forward`` for a batch of B grasps; all poses in O [m].

    link_poses: B×L×4×4 X_O<link>, order ``link_names`` (the SDF's <link> order).
    tip_poses: B×T×4×4 X_O<tip>, order ``tip_names``; tip_positions: B×T×3.
    hand_pose: B×4×4 X_OH (the input, as a matrix); approach_axis: B×3 (+z of H in O).
    points, normals: B×P×3 surface samples and outward unit normals in O (transposed views of
        B×3×P storage; call ``.contiguous()`` before ``.view``).
    point_area: P [m^2]; point_link_index: P (index into link_names);
    palm_mask, pad_mask: P booleans (palm front face; finger pad faces).
    joint_positions: B×J values of every SDF joint (``joint_names``, tree order), mimics applied.
    """

    link_names: tuple[str, ...]
    link_poses: torch.Tensor
    tip_names: tuple[str, ...]
    tip_poses: torch.Tensor
    tip_positions: torch.Tensor
    hand_pose: torch.Tensor
    approach_axis: torch.Tensor
    points: torch.Tensor
    normals: torch.Tensor
    point_area: torch.Tensor
    point_link_index: torch.Tensor
    palm_mask: torch.Tensor
    pad_mask: torch.Tensor
    joint_names: tuple[str, ...]
    joint_positions: torch.Tensor
