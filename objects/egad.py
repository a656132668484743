"""EGAD-like procedural objects (the paper's second test set is EGAD!, which no registry carries).

Object ``index`` of seed ``seed`` is drawn from its own generator
``numpy.random.default_rng(SeedSequence([seed, index]))``, so it is reproducible on its own,
independent of how many other objects are made or in which order. Recipe:

1. Implicit field on a ``grid_resolution``^3 grid over ``[-1, 1]^3``: a sum of ``n_blobs``
   Gaussian RBF blobs (unit weight, width ``sigma ~ U(0.08, 0.20) * min(1, (4 / n_blobs)^0.25)``,
   so that many blobs do not fill a ball) whose centres form a random tree: each new centre is
   a random-direction step from a random earlier one, of length ``U(0.85, 1.15)`` times the sum
   of the two blobs' level-set radii, so neighbours touch with a neck between them. Then
   ``n_blobs // 4`` carving blobs (weight -1) near random centres make concavities, and a
   low-frequency random Fourier field (4 cosines of amplitude 0.04, wave numbers pi/2 x 1-3)
   roughens the surface. ``n_blobs`` is the difficulty knob: object ``i`` uses
   ``blob_levels[i % len(blob_levels)]`` (default 2, 4, 8, 16).
2. Zero padding, ``skimage.measure.marching_cubes`` at level 0.5, merged vertices, the largest
   connected component, Taubin smoothing (``trimesh.smoothing.filter_taubin``).
3. Uniform scaling so that the largest axis-aligned extent is ``U(min_extent, max_extent)``
   (default 5-15 cm).
4. Rejection: a draw that is not watertight, has no surface or fewer than 200 faces is redrawn
   from the same generator (deterministic), at most ``max_attempts`` times.

Complexity (column ``complexity``, bits): the area-weighted Shannon entropy of the distribution
of dimensionless discrete Gaussian curvature ``kappa_v = (angle deficit_v / A_v) * A / (4 pi)``
(``A_v`` one third of the area of the faces around vertex ``v``, ``A`` the total area; a sphere
has ``kappa = 1`` everywhere), histogrammed in 100 bins over ``[-4, 6]`` (values clipped). This
follows EGAD's use of the entropy of the curvature distribution as morphological complexity
(Page et al. 2003); near-spheres score low, lumpy or carved shapes score high.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from skimage.measure import marching_cubes

from objects.builder import MeshObjectSpec, build_mesh_object
from objects.config import CollisionConfig, EgadConfig, HandFitConfig
from objects.errors import MeshProcessingError
from objects.manifest import ObjectRecord
from objects.mesh_tools import largest_component

__all__ = [
    "EgadShape",
    "build_egad_object",
    "curvature_entropy",
    "egad_name",
    "egad_rng",
    "generate_egad_mesh",
]

_log = logging.getLogger(__name__)

_LEVEL = 0.5
_SIGMA_RANGE = (0.08, 0.20)
_SIGMA_REFERENCE_BLOBS = 4
_STEP_RANGE = (0.85, 1.15)
_CARVE_WEIGHT = -1.0
_FOURIER_AMPLITUDE = 0.04
_FOURIER_TERMS = 4
_MIN_FACES = 200
_KAPPA_BINS = np.linspace(-4.0, 6.0, 101)


@dataclass(frozen=True)
class EgadShape:
    """One generated shape (metres, not yet centred)."""

    mesh: trimesh.Trimesh
    n_blobs: int
    attempt: int
    """0 for the first draw; > 0 when earlier draws were rejected."""
    complexity: float
    """Curvature entropy [bits]."""


def egad_name(seed: int, index: int) -> str:
    """Name of object ``index`` of seed ``seed``, e.g. ``egad_s0_0007``."""
    return f"egad_s{seed}_{index:04d}"


def egad_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of object ``index`` of seed ``seed`` (independent per object)."""
    if seed < 0 or index < 0:
        raise MeshProcessingError(f"seed and index must be >= 0, got {seed}, {index}")
    return np.random.default_rng(np.random.SeedSequence([seed, index]))


def _blob_radius(sigma: float) -> float:
    """Radius of the level-0.5 sphere of one unit-weight blob of width ``sigma``."""
    return sigma * np.sqrt(2.0 * np.log(1.0 / _LEVEL))


def _blob_centres(rng: np.random.Generator, sigmas: np.ndarray) -> np.ndarray:
    centres = [rng.uniform(-0.1, 0.1, size=3)]
    n = len(sigmas)
    for _ in range(n - 1):
        parent = int(rng.integers(len(centres)))
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction) + 1e-12
        reach = _blob_radius(sigmas[parent]) + _blob_radius(sigmas[len(centres)])
        step = rng.uniform(*_STEP_RANGE) * reach
        centres.append(np.clip(centres[parent] + step * direction, -0.6, 0.6))
    return np.array(centres)


def _field(rng: np.random.Generator, n_blobs: int, resolution: int) -> np.ndarray:
    axis = np.linspace(-1.0, 1.0, resolution)
    x = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)
    shrink = min(1.0, (_SIGMA_REFERENCE_BLOBS / n_blobs) ** 0.25)
    sigmas = shrink * rng.uniform(*_SIGMA_RANGE, size=n_blobs)
    centres = _blob_centres(rng, sigmas)
    values = np.zeros(x.shape[:3])
    for centre, sigma in zip(centres, sigmas, strict=True):
        values += np.exp(-np.sum((x - centre) ** 2, axis=-1) / (2.0 * sigma**2))
    for _ in range(n_blobs // 4):
        centre = centres[int(rng.integers(len(centres)))] + rng.normal(scale=0.2, size=3)
        sigma = rng.uniform(*_SIGMA_RANGE)
        values += _CARVE_WEIGHT * np.exp(-np.sum((x - centre) ** 2, axis=-1) / (2 * sigma**2))
    for _ in range(_FOURIER_TERMS):
        k = rng.integers(1, 4, size=3) * rng.choice([-1, 1], size=3) * np.pi / 2.0
        phase = rng.uniform(0.0, 2.0 * np.pi)
        values += _FOURIER_AMPLITUDE * np.cos(x @ k + phase)
    return values


def _surface(values: np.ndarray, smoothing_iterations: int) -> trimesh.Trimesh | None:
    padded = np.pad(values, 1, constant_values=0.0)
    if padded.max() <= _LEVEL or padded.min() >= _LEVEL:
        return None
    spacing = 2.0 / (values.shape[0] - 1)
    vertices, faces, _, _ = marching_cubes(padded, level=_LEVEL, spacing=(spacing,) * 3)
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    mesh = largest_component(mesh)
    trimesh.smoothing.filter_taubin(mesh, lamb=0.5, nu=0.53, iterations=smoothing_iterations)
    if len(mesh.faces) < _MIN_FACES or not mesh.is_watertight:
        return None
    trimesh.repair.fix_winding(mesh)
    if mesh.volume < 0.0:
        mesh.invert()
    return mesh


def curvature_entropy(mesh: trimesh.Trimesh) -> float:
    """Area-weighted entropy [bits] of the dimensionless Gaussian curvature (module docstring)."""
    vertex_area = np.zeros(len(mesh.vertices))
    np.add.at(vertex_area, mesh.faces.ravel(), np.repeat(mesh.area_faces / 3.0, 3))
    valid = vertex_area > 0.0
    kappa = mesh.vertex_defects[valid] / vertex_area[valid] * mesh.area / (4.0 * np.pi)
    kappa = np.clip(kappa, _KAPPA_BINS[0], _KAPPA_BINS[-1])
    weights, _ = np.histogram(kappa, bins=_KAPPA_BINS, weights=vertex_area[valid])
    p = weights[weights > 0.0] / weights.sum()
    return float(-np.sum(p * np.log2(p)))


def generate_egad_mesh(seed: int, index: int, config: EgadConfig) -> EgadShape:
    """Draw object ``index`` of seed ``seed``, scaled to metres (see the module docstring).

    Raises:
        MeshProcessingError: if no acceptable shape is drawn in ``config.max_attempts`` tries.
    """
    rng = egad_rng(seed, index)
    n_blobs = config.blob_levels[index % len(config.blob_levels)]
    for attempt in range(config.max_attempts):
        mesh = _surface(_field(rng, n_blobs, config.grid_resolution), config.smoothing_iterations)
        largest = rng.uniform(config.min_extent, config.max_extent)
        if mesh is None:
            _log.debug("%s: draw %d rejected", egad_name(seed, index), attempt)
            continue
        mesh.apply_scale(largest / float(mesh.extents.max()))
        return EgadShape(mesh, n_blobs, attempt, curvature_entropy(mesh))
    raise MeshProcessingError(
        f"{egad_name(seed, index)}: no watertight shape in {config.max_attempts} draws"
    )


def build_egad_object(
    seed: int,
    index: int,
    root: Path,
    density: float,
    hand: HandFitConfig,
    collision: CollisionConfig,
    config: EgadConfig,
) -> ObjectRecord:
    """Generate object ``index`` of seed ``seed`` into ``<root>/egad/<name>/``."""
    shape = generate_egad_mesh(seed, index, config)
    name = egad_name(seed, index)
    spec = MeshObjectSpec(
        set_name="egad",
        name=name,
        source=f"egad-like:seed={seed},index={index},blobs={shape.n_blobs},attempt={shape.attempt}",
        watertight_original=True,
        repair="none",
        complexity=shape.complexity,
    )
    return build_mesh_object(shape.mesh, spec, root, density, hand, collision)
