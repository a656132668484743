"""Multi-FinGAN's losses on a batch of generated, refined hands (all in the objects' frames).

- contact: mean |signed distance| [m] beyond a dead zone of the hand's contact vertices (those
  near the object in many dataset grasps, :func:`contact_vertices`) to the object: a vertex
  within the dead zone counts as touching (0). Without one, the refined fingertips (closed to
  the refinement's offset) dominate the mean, and moving the palm closer makes the fingers
  re-close where they lie farther, so the loss held the palm away from the object;
- interpenetration: the volume the hand's surface samples enclose inside the object, each
  sample's area times its depth, in units of 1 cm^2 x 1 m (so 1 cm^3 inside weighs as much as a
  1 cm contact gap);
- table: how far [m] the hand's lowest sample lies below the table plane raised by a margin (the
  table the object stands on in the view; the data's grasps all clear it, and without this term
  nothing kept the generated palm and knuckles out of the table): 1 cm into the table weighs as
  much as a 1 cm contact gap;
- orientation: 1 - cos(angle between the approach axis and the direction from the palm to the
  object centre);
- classification: binary cross-entropy of the 7 class logits against the object's class vector
  (positive classes weighted by inverse frequency);
- adversarial: Wasserstein critic with gradient penalty.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["contact_loss", "contact_vertices", "gradient_penalty", "interpenetration_loss",
           "orientation_loss", "table_loss"]

CM2 = 1e-4  # [m^2]


def contact_vertices(distances: torch.Tensor, near: float, fraction: float) -> torch.Tensor:
    """Indices of the vertices within ``near`` [m] of the object in at least ``fraction`` of
    the grasps; distances: G x P signed distances of the dataset grasps' hand samples."""
    share = (distances.abs() < near).float().mean(0)
    return torch.nonzero(share >= fraction).view(-1)


def contact_loss(d: torch.Tensor, vertices: torch.Tensor, dead_zone: float = 0.0
                 ) -> torch.Tensor:
    """Per grasp (B): mean of max(|d| - ``dead_zone``, 0) [m] over the contact vertices;
    d: B x P."""
    return torch.relu(d[:, vertices].abs() - dead_zone).mean(1)


def interpenetration_loss(d: torch.Tensor, area: torch.Tensor) -> torch.Tensor:
    """Per grasp (B): sum of area x depth inside [cm^2 m]; d: B x P, area: P [m^2]."""
    return (torch.relu(-d) * (area / CM2)).sum(1)


def table_loss(points: torch.Tensor, plane: torch.Tensor, margin: float = 0.0
               ) -> torch.Tensor:
    """Per grasp (B): how far [m] the hand's lowest sample lies below the plane raised by
    ``margin`` (0 when every sample clears it: the trial's table check, as a hinge); points:
    B x P x 3, plane: B x 4 (n . p + offset >= 0 above it), in the same frame."""
    height = (points * plane[:, None, :3]).sum(-1) + plane[:, 3:]
    return torch.relu(margin - height.amin(1))


def orientation_loss(R: torch.Tensor, T: torch.Tensor, centre: torch.Tensor) -> torch.Tensor:
    """Per grasp (B): 1 - cos(approach z of R, centre - T)."""
    return 1.0 - F.cosine_similarity(R[:, :, 2], centre - T, dim=1)


def gradient_penalty(critic, real: torch.Tensor, fake: torch.Tensor,
                     generator: torch.Generator | None = None) -> torch.Tensor:
    """WGAN-GP: (|grad critic| - 1)^2 at random points between real and fake samples."""
    alpha = torch.rand(len(real), 1, dtype=real.dtype, generator=generator)
    mixed = (alpha * real + (1.0 - alpha) * fake).requires_grad_(True)
    grad, = torch.autograd.grad(critic(mixed).sum(), mixed, create_graph=True)
    return ((grad.norm(dim=1) - 1.0) ** 2).mean()
