"""Manifest rows (:class:`ObjectRecord`), CSV reading/writing and look-up by name.

One CSV per set at ``<root>/<set>/manifest.csv`` and a combined ``<root>/manifest.csv`` with the
rows of every set present. Columns are documented in ``objects/README.md``; paths in
the ``sdf``, ``obj`` and ``collision_prefix`` columns are relative to ``<root>``.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from objects.config import DEFAULT_OUTPUT_ROOT, SET_NAMES
from objects.errors import ManifestError, UnknownObjectError
from objects.splits import object_family

__all__ = [
    "MANIFEST_COLUMNS",
    "MANIFEST_NAME",
    "ObjectRecord",
    "find_object",
    "load_manifest",
    "write_combined_manifest",
    "write_manifest",
]

_log = logging.getLogger(__name__)

MANIFEST_NAME = "manifest.csv"


@dataclass(frozen=True)
class ObjectRecord:
    """One object of a set: geometry, mass properties and files (SI units)."""

    set_name: str
    """``ycb``, ``egad`` or ``primitives`` (CSV column ``set``)."""
    name: str
    split: str
    """``train``, ``val`` or ``test`` (see :mod:`objects.splits`)."""
    extents_x: float
    """Axis-aligned extent [m] along the object frame's x axis."""
    extents_y: float
    extents_z: float
    mass: float
    """[kg], volume x density."""
    volume: float
    """[m^3]."""
    density: float
    """[kg/m^3]."""
    ixx: float
    """Rotational inertia [kg m^2] about the centre of mass (= the object frame origin)."""
    iyy: float
    izz: float
    ixy: float
    ixz: float
    iyz: float
    watertight: bool
    """Whether the mesh the mass properties come from is watertight (after repair)."""
    watertight_original: bool
    """Whether the source mesh was watertight before any repair."""
    repair: str
    """``none``, ``removed_fin_faces``, ``filled_holes``, ``voxel_remesh`` or ``failed``."""
    mass_valid: bool
    """False when the mass properties come from a non-watertight mesh (do not trust them)."""
    fits_hand: bool
    complexity: float
    """EGAD curvature entropy [bits]; NaN for the other sets (empty CSV cell)."""
    source: str
    collision_method: str
    """``coacd``, ``convex_hull``, ``convex_hull_near_convex``, ``convex_hull_fallback`` or
    ``analytic``."""
    n_collision_pieces: int
    collision_seconds: float
    """Wall time [s] of the collision geometry computation."""
    n_faces: int
    """Faces of the visual mesh."""
    sdf: str
    """SDFormat file, relative to the root."""
    obj: str
    """Visual OBJ mesh (centred at the centre of mass), relative to the root."""
    root: Path = field(default=DEFAULT_OUTPUT_ROOT, compare=False)
    """Root folder the relative paths are resolved against (not a CSV column)."""

    @property
    def family(self) -> str:
        """The object's family (:func:`objects.splits.object_family`; not a CSV column)."""
        return object_family(self.set_name, self.name)

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned extents [m] as an array ``(x, y, z)``."""
        return np.array([self.extents_x, self.extents_y, self.extents_z])

    @property
    def inertia(self) -> np.ndarray:
        """3x3 rotational inertia [kg m^2] about the centre of mass, object-frame axes."""
        return np.array(
            [
                [self.ixx, self.ixy, self.ixz],
                [self.ixy, self.iyy, self.iyz],
                [self.ixz, self.iyz, self.izz],
            ]
        )

    @property
    def sdf_path(self) -> Path:
        return self.root / self.sdf

    @property
    def obj_path(self) -> Path:
        return self.root / self.obj

    @property
    def collision_paths(self) -> list[Path]:
        """The convex collision pieces ``<name>_col_<k>.obj``."""
        folder = self.obj_path.parent
        return [folder / f"{self.name}_col_{k}.obj" for k in range(self.n_collision_pieces)]


_FIELDS = [f for f in dataclasses.fields(ObjectRecord) if f.name != "root"]
MANIFEST_COLUMNS: tuple[str, ...] = tuple(
    "set" if f.name == "set_name" else f.name for f in _FIELDS
)


def _to_cell(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def _from_cell(kind: object, text: str, column: str) -> object:
    if kind in (bool, "bool"):
        if text not in ("true", "false"):
            raise ManifestError(f"column {column!r}: expected true/false, got {text!r}")
        return text == "true"
    if kind in (float, "float"):
        return math.nan if text == "" else float(text)
    if kind in (int, "int"):
        return int(text)
    return text


def write_manifest(records: list[ObjectRecord], path: Path) -> Path:
    """Write ``records`` as a CSV with :data:`MANIFEST_COLUMNS`; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(MANIFEST_COLUMNS)
        for record in records:
            writer.writerow([_to_cell(getattr(record, f.name)) for f in _FIELDS])
    _log.info("wrote %d rows to %s", len(records), path)
    return path


def _read_csv(path: Path, root: Path) -> list[ObjectRecord]:
    with path.open(newline="") as stream:
        reader = csv.DictReader(stream)
        missing = [c for c in MANIFEST_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ManifestError(f"{path}: missing columns {missing}")
        records = []
        for row in reader:
            values = {}
            for f, column in zip(_FIELDS, MANIFEST_COLUMNS, strict=True):
                try:
                    values[f.name] = _from_cell(f.type, row[column], column)
                except ValueError as error:
                    raise ManifestError(f"{path}: bad value in column {column!r}") from error
            records.append(ObjectRecord(**values, root=root))
    return records


def write_combined_manifest(root: Path) -> Path:
    """Concatenate every ``<root>/<set>/manifest.csv`` present into ``<root>/manifest.csv``."""
    records: list[ObjectRecord] = []
    for set_name in SET_NAMES:
        path = root / set_name / MANIFEST_NAME
        if path.is_file():
            records.extend(_read_csv(path, root))
    return write_manifest(records, root / MANIFEST_NAME)


def load_manifest(root: Path | str = DEFAULT_OUTPUT_ROOT) -> list[ObjectRecord]:
    """Read the combined manifest ``<root>/manifest.csv``.

    Raises:
        ManifestError: if the file is missing or malformed.
    """
    root = Path(root)
    path = root / MANIFEST_NAME
    if not path.is_file():
        raise ManifestError(
            f"no manifest at {path}; build it with `python apps/make_objects.py --out {root}`"
        )
    return _read_csv(path, root)


def find_object(
    name: str, root: Path | str = DEFAULT_OUTPUT_ROOT, set_name: str | None = None
) -> ObjectRecord:
    """The manifest row of object ``name`` (optionally only within ``set_name``).

    Raises:
        UnknownObjectError: if no row has that name; the message lists valid names.
        ManifestError: if the manifest is missing or malformed.
    """
    records = load_manifest(root)
    if set_name is not None:
        records = [r for r in records if r.set_name == set_name]
    for record in records:
        if record.name == name:
            return record
    raise UnknownObjectError(name, sorted(r.name for r in records))
