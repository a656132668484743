"""One grasp of the training data as the trial's grasp source (``trial.grasp_sources``' seam):
the audit's only candidate, handed to ``trial.run.run_trial(source=...)``.

The data's grasps are in the object's true frame O; the trial's oracle perception gives the
true mesh in its own frame Ô (world-aligned, at the placed mesh's centroid:
``trial.perception_stage.oracle_estimate``). The oracle's mesh is the true mesh moved by the
object's settled pose, vertex for vertex, so the source finds X_ÔO by fitting the true mesh's
vertices onto it (Kabsch) and hands on X_ÔH = X_ÔO X_OH; a mesh that does not fit (another
object, another mesh version) is a failed source stage, never a grasp in a guessed frame.

The pre-grasp posture is the one a Multi-FinGAN grasp has (``trial.grasp_sources.multifingan``):
the grasp's closed posture opened by the pre-grasp gap, approached in it (or wider where that
approach would collide, ``PRESHAPE_OPENINGS``), the fingers moved to it at the grasp pose and
closed from there. The trial then evaluates, ranks, plans, executes and judges it as any other.

It follows the pattern of a source module (``tests/trial/fixed_source.py``: a name, a hand, a
``generate``) but is not registered: it is one given grasp, not a source a user picks by name,
and registering it would add it to every app's ``--grasp-source`` choices.
"""

from __future__ import annotations

import numpy as np

from cell.barrett import opened_posture
from planner.hand import PlannerHand
from trial.grasp_sources import CandidateSet
from trial.grasp_sources.multifingan import PRESHAPE_OPENINGS

__all__ = ["DataGraspSource", "fit_frame"]

FIT_TOLERANCE = 1e-5
"""[m] largest distance between the oracle's vertices and the true ones moved by the fitted
pose (float rounding of the placed mesh is ~1e-9)."""


def fit_frame(points_A: np.ndarray, points_B: np.ndarray) -> tuple[np.ndarray, float]:
    """X_BA (4 x 4) taking points given in A onto the same points given in B (Kabsch, no
    scaling), and the largest residual [m]."""
    a, b = np.asarray(points_A, float), np.asarray(points_B, float)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, cb - R @ ca
    residual = float(np.max(np.linalg.norm(a @ R.T + X[:3, 3] - b, axis=1)))
    return X, residual


class DataGraspSource:
    """The grasp ``X_OH`` (4 x 4, true frame O) with closed posture ``q`` (7 [rad]) of the
    object whose true mesh has ``vertices_O``; ``pregrasp_gap`` [rad] opens the closed posture
    into the pre-grasp."""

    name = "grasp_data"

    def __init__(self, X_OH: np.ndarray, q: np.ndarray, vertices_O: np.ndarray,
                 pregrasp_gap: float, hand: PlannerHand | None = None) -> None:
        self.X_OH = np.asarray(X_OH, float).reshape(4, 4)
        self.q = np.asarray(q, float).reshape(7)
        self.vertices_O = np.asarray(vertices_O, float)
        self.pregrasp_gap = float(pregrasp_gap)
        self.hand = hand or PlannerHand()

    def generate(self, obj, table_plane_O=None, view=None) -> CandidateSet:
        """The one candidate in the frame of ``obj`` (``planner.evaluate.ObjectInfo`` of the
        oracle's mesh); the table and the view are not needed."""
        vertices = np.asarray(obj.sdf.mesh.vertices, float)
        if vertices.shape != self.vertices_O.shape:
            return CandidateSet(False, f"grasp_data: the estimate's mesh has {len(vertices)} "
                                f"vertices, the object's true mesh {len(self.vertices_O)}: "
                                "not its true mesh (oracle perception is needed)")
        X_OhatO, residual = fit_frame(self.vertices_O, vertices)
        if residual > FIT_TOLERANCE:
            return CandidateSet(False, f"grasp_data: the estimate's mesh is not the true mesh "
                                f"moved rigidly (residual {residual:.2e} m > {FIT_TOLERANCE} m)")
        X_OhatH = X_OhatO @ self.X_OH
        q_pregrasp = np.array([opened_posture(self.q, self.pregrasp_gap)])
        return CandidateSet(True, "ok", X_OhatH[None], q_pregrasp,
                            metadata={"X_OhatO": X_OhatO.tolist(), "fit_residual_m": residual,
                                      "pregrasp_gap": self.pregrasp_gap},
                            preshape_openings=PRESHAPE_OPENINGS, close_from_pregrasp=True)
