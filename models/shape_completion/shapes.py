"""Procedural training shapes for shape completion: the flat-faced, thin and concave kinds the
object sets have few of (boxes of every aspect ratio down to plates, L- and T-shaped blocks,
rectangular and round frusta, bent capsules, cups and bowls).

They are drawn from their own seeded generator and are not objects of any set, so they add
training data without touching the family-wise splits (their seeds are disjoint from anything
a benchmark holds out: training uses seeds ``train_seed``, the held-out procedural check
``test_seed``). Every mesh is watertight, in metres, centred at its bounding-box centre, with
its largest extent in ``extent`` (hand size).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

__all__ = ["SHAPE_KINDS", "ProceduralShapeConfig", "procedural_shape", "procedural_shapes"]

SHAPE_KINDS = ("box", "plate", "l_block", "t_block", "rect_frustum", "round_frustum",
               "bent_capsule", "cup", "bowl")


@dataclass(frozen=True)
class ProceduralShapeConfig:
    extent: tuple[float, float] = (0.05, 0.16)
    """[m] range of the largest extent."""
    min_thickness: float = 0.008
    """[m] thinnest side (plates, walls)."""
    sections: int = 48
    """Segments of round shapes."""


def _box(rng, c: ProceduralShapeConfig) -> trimesh.Trimesh:
    big = rng.uniform(*c.extent)
    return trimesh.creation.box(big * np.array([1.0, *rng.uniform(0.25, 1.0, 2)]))


def _plate(rng, c: ProceduralShapeConfig) -> trimesh.Trimesh:
    big = rng.uniform(*c.extent)
    return trimesh.creation.box((big, big * rng.uniform(0.3, 1.0),
                                 rng.uniform(c.min_thickness, 0.025)))


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.union(parts, engine="manifold")


def _bar_block(rng, c: ProceduralShapeConfig, tee: bool) -> trimesh.Trimesh:
    length = rng.uniform(*c.extent)
    width = rng.uniform(max(c.min_thickness, 0.15 * length), 0.4 * length)
    depth = rng.uniform(c.min_thickness * 2, 0.5 * length)
    leg = rng.uniform(0.4, 1.0) * length
    bar = trimesh.creation.box((length, width, depth))
    stem = trimesh.creation.box((width, leg, depth))
    x = 0.0 if tee else (length - width) / 2
    stem.apply_translation((x, (leg + width) / 2 - 1e-4, 0.0))
    return _union([bar, stem])


def _rect_frustum(rng, c: ProceduralShapeConfig) -> trimesh.Trimesh:
    h = rng.uniform(*c.extent)
    bottom = h * rng.uniform(0.3, 1.0, 2) / 2
    top = bottom * rng.uniform(0.2, 0.9)
    corners = [(sx * b[0], sy * b[1], z) for b, z in ((bottom, 0.0), (top, h))
               for sx in (-1, 1) for sy in (-1, 1)]
    return trimesh.convex.convex_hull(np.array(corners))


def _revolved(profile: np.ndarray, c: ProceduralShapeConfig) -> trimesh.Trimesh:
    return trimesh.creation.revolve(profile, sections=c.sections)


def _round_frustum(rng, c: ProceduralShapeConfig) -> trimesh.Trimesh:
    h = rng.uniform(*c.extent)
    r0 = h * rng.uniform(0.15, 0.5)
    r1 = r0 * rng.uniform(0.2, 1.6)
    return _revolved(np.array([[0, 0], [r0, 0], [r1, h], [0, h]]), c)


def _bent_capsule(rng, c: ProceduralShapeConfig) -> trimesh.Trimesh:
    length = rng.uniform(*c.extent) / 2
    low = max(c.min_thickness, 0.08 * length)
    radius = rng.uniform(low, max(low * 1.2, 0.3 * length))
    angle = rng.uniform(np.radians(25), np.radians(110))
    parts = []
    for sign in (-1.0, 1.0):
        part = trimesh.creation.capsule(height=length, radius=radius, count=[16, 16])
        part.apply_translation((0.0, 0.0, length / 2))
        part.apply_transform(trimesh.transformations.rotation_matrix(sign * angle / 2,
                                                                     (1.0, 0.0, 0.0)))
        parts.append(part)
    return _union(parts)


def _vessel(rng, c: ProceduralShapeConfig, bowl: bool) -> trimesh.Trimesh:
    size = rng.uniform(*c.extent)
    r = size / 2 if bowl else size * rng.uniform(0.2, 0.4)
    h = size * rng.uniform(0.25, 0.5) if bowl else size
    wall = rng.uniform(c.min_thickness * 0.5, max(c.min_thickness, 0.12 * r))
    foot = r * (rng.uniform(0.4, 0.7) if bowl else 1.0)
    profile = np.array([[0, 0], [foot, 0], [r, h], [r - wall, h], [foot - wall, wall],
                        [0, wall]])
    return _revolved(profile, c)


_MAKERS = {
    "box": _box, "plate": _plate,
    "l_block": lambda rng, c: _bar_block(rng, c, tee=False),
    "t_block": lambda rng, c: _bar_block(rng, c, tee=True),
    "rect_frustum": _rect_frustum, "round_frustum": _round_frustum,
    "bent_capsule": _bent_capsule,
    "cup": lambda rng, c: _vessel(rng, c, bowl=False),
    "bowl": lambda rng, c: _vessel(rng, c, bowl=True),
}


def procedural_shape(kind: str, seed: int, index: int,
                     config: ProceduralShapeConfig = ProceduralShapeConfig()) -> trimesh.Trimesh:
    """Shape ``index`` of ``kind`` from generator ``SeedSequence([seed, kind, index])``."""
    if kind not in _MAKERS:
        raise ValueError(f"unknown shape kind {kind!r}; valid: {', '.join(SHAPE_KINDS)}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, SHAPE_KINDS.index(kind), index]))
    mesh = _MAKERS[kind](rng, config)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    largest = float(mesh.extents.max())
    if largest > config.extent[1]:  # composite shapes (blocks, capsules) can outgrow it
        mesh.apply_scale(config.extent[1] / largest)
    if not mesh.is_watertight:
        raise RuntimeError(f"procedural {kind} {index} (seed {seed}) is not watertight")
    return mesh


def procedural_shapes(count: int, seed: int, kinds: tuple[str, ...] = SHAPE_KINDS,
                      config: ProceduralShapeConfig = ProceduralShapeConfig()
                      ) -> list[tuple[str, trimesh.Trimesh]]:
    """``count`` shapes, the kinds in turn: ``[(name, mesh), ...]``, names
    ``procedural/<kind>_<index>``."""
    out = []
    for k in range(count):
        kind, index = kinds[k % len(kinds)], k // len(kinds)
        out.append((f"procedural/{kind}_{index:03d}", procedural_shape(kind, seed, index,
                                                                        config)))
    return out
