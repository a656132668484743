"""Tests of objects: primitives, EGAD-like generation, YCB conversion, splits, SDFs."""

from __future__ import annotations

import importlib.util
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from objects import (
    PRIMITIVES,
    SPLIT_NAMES,
    EgadConfig,
    HandFitConfig,
    ObjectsError,
    ObjectSetConfig,
    ObjectSetConfigError,
    UnknownObjectError,
    analytic_properties,
    assign_split,
    find_object,
    fits_hand,
    generate_egad_mesh,
    load_manifest,
    mass_properties,
    materialize_objects,
    primitive_mesh,
    repair_mesh,
    split_names,
    ycb_mesh_path,
    ycb_names,
)
from objects.config import CollisionConfig
from objects.mesh_tools import decimated_hull

REPO = Path(__file__).resolve().parents[2]
# Small YCB meshes: a watertight one and one that needs the fin-face repair.
YCB_SMALL = ("058_golf_ball", "005_tomato_soup_can")
PRIMITIVE_SAMPLE = ("box_4x8x16", "cylinder_r3_h10", "sphere_r3")
DENSITY = 800.0


@pytest.fixture(scope="module")
def materialized(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("objects")
    config = ObjectSetConfig(
        root=root,
        names=YCB_SMALL + PRIMITIVE_SAMPLE,
        egad=EgadConfig(count=2),
        seed=3,
        workers=1,
    )
    result = materialize_objects(config)
    return root, result


def _drake_body(sdf_path: Path, name: str):
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.001)
    (model,) = Parser(plant).AddModels(str(sdf_path))
    plant.Finalize()
    return plant.GetBodyByName(name, model)


@pytest.mark.parametrize("spec", PRIMITIVES, ids=lambda spec: spec.name)
def test_primitive_mesh_matches_analytic(spec):
    exact = analytic_properties(spec, DENSITY)
    measured = mass_properties(primitive_mesh(spec), DENSITY)
    assert measured.volume == pytest.approx(exact.volume, rel=5e-3)
    assert measured.mass == pytest.approx(exact.mass, rel=5e-3)
    np.testing.assert_allclose(measured.p_MCm, 0.0, atol=1e-9)
    scale = np.abs(exact.I_Cm).max()
    np.testing.assert_allclose(measured.I_Cm, exact.I_Cm, atol=1e-2 * scale)


def test_egad_is_deterministic_watertight_and_sized():
    config = EgadConfig(count=4)
    for index in range(4):
        first = generate_egad_mesh(11, index, config)
        second = generate_egad_mesh(11, index, config)
        np.testing.assert_array_equal(first.mesh.vertices, second.mesh.vertices)
        np.testing.assert_array_equal(first.mesh.faces, second.mesh.faces)
        assert first.mesh.is_watertight
        assert 0.05 - 1e-9 <= first.mesh.extents.max() <= 0.15 + 1e-9
        assert first.n_blobs == config.blob_levels[index % len(config.blob_levels)]
        assert np.isfinite(first.complexity) and first.complexity > 0.0
    other = generate_egad_mesh(12, 0, config)
    assert not np.array_equal(other.mesh.vertices, generate_egad_mesh(11, 0, config).mesh.vertices)


def test_materialize_succeeds_and_writes_layout(materialized):
    root, result = materialized
    assert result.success, result.status
    assert result.status == "ok"
    assert set(result.set_seconds) == {"ycb", "egad", "primitives"}
    assert (root / "manifest.csv").is_file()
    for set_name in ("ycb", "egad", "primitives"):
        assert (root / set_name / "manifest.csv").is_file()
    names = {r.name for r in load_manifest(root)}
    assert names == set(YCB_SMALL) | set(PRIMITIVE_SAMPLE) | {"egad_s3_0000", "egad_s3_0001"}


@pytest.mark.parametrize("name", YCB_SMALL)
def test_ycb_object_converted(materialized, name):
    root, _ = materialized
    record = find_object(name, root)
    assert record.set_name == "ycb"
    mesh = trimesh.load_mesh(record.obj_path)
    assert mesh.is_watertight
    # 9 significant digits in the OBJ: the reloaded centre of mass is at the origin to ~1e-9 m.
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-6)
    np.testing.assert_allclose(record.extents, mesh.extents, atol=1e-8)
    source = trimesh.load_mesh(ycb_mesh_path(name))
    assert record.volume == pytest.approx(abs(source.volume), rel=1e-3)
    assert record.mass == pytest.approx(record.volume * DENSITY, rel=1e-12)
    assert record.watertight and record.mass_valid
    assert record.watertight_original == source.is_watertight
    assert record.repair == ("none" if source.is_watertight else "removed_fin_faces")
    assert record.fits_hand
    # The golf ball is near-convex (volume / hull volume > 0.95): one hull; the can is not.
    expected = "convex_hull_near_convex" if name == "058_golf_ball" else "coacd"
    assert record.collision_method == expected
    assert record.n_collision_pieces >= 1
    if expected == "convex_hull_near_convex":  # the scan's 8 000-face hull, decimated
        hull = trimesh.load_mesh(record.collision_paths[0])
        assert len(hull.vertices) <= CollisionConfig().single_hull_vertices
        assert hull.is_watertight and hull.volume > 0.97 * mesh.convex_hull.volume
    assert all(path.is_file() for path in record.collision_paths)
    assert record.sdf == f"ycb/{name}/{name}.sdf"
    assert record.split == assign_split("ycb", name)


def test_every_sdf_parses_in_drake_with_manifest_mass(materialized):
    root, _ = materialized
    for record in load_manifest(root):
        text = record.sdf_path.read_text()
        assert 'xmlns:drake="http://drake.mit.edu"' in text and "package://" not in text
        body = _drake_body(record.sdf_path, record.name)
        assert body.default_mass() == pytest.approx(record.mass, rel=1e-12)
        inertia = body.default_spatial_inertia().CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(inertia, record.inertia, atol=1e-12 * max(record.mass, 1.0))
        np.testing.assert_allclose(body.default_com(), 0.0, atol=1e-12)


def test_drake_mesh_inertia_agrees_with_manifest(materialized):
    from pydrake.geometry import Mesh
    from pydrake.multibody.tree import CalcSpatialInertia

    root, _ = materialized
    for record in load_manifest(root):
        if record.set_name == "primitives":
            continue
        M = CalcSpatialInertia(Mesh(str(record.obj_path)), record.density)
        assert M.get_mass() == pytest.approx(record.mass, rel=1e-6)
        np.testing.assert_allclose(M.get_com(), 0.0, atol=1e-6)
        inertia = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        scale = np.abs(record.inertia).max()
        np.testing.assert_allclose(inertia, record.inertia, atol=1e-6 * scale)


def test_object_folder_is_relocatable(materialized, tmp_path):
    root, _ = materialized
    record = find_object("058_golf_ball", root)
    moved = tmp_path / "elsewhere"
    shutil.copytree(record.sdf_path.parent, moved)
    body = _drake_body(moved / f"{record.name}.sdf", record.name)
    assert body.default_mass() == pytest.approx(record.mass)


def test_egad_and_primitive_rows(materialized):
    root, _ = materialized
    for record in load_manifest(root):
        if record.set_name == "egad":
            assert record.watertight and record.mass_valid and record.complexity > 0.0
            assert 0.05 - 1e-9 <= record.extents.max() <= 0.15 + 1e-9
        elif record.set_name == "primitives":
            assert record.collision_method == "analytic" and np.isnan(record.complexity)
            assert "<box>" in record.sdf_path.read_text() or record.name[:3] != "box"


EGAD_PINS = ["train", "test", "test", "train", "test", "train"]


def test_splits_are_deterministic_disjoint_and_documented():
    names = [f"egad_s0_{i:04d}" for i in range(400)]
    groups = split_names("egad", names)
    assert set(groups) == set(SPLIT_NAMES)
    members = [set(groups[s]) for s in SPLIT_NAMES]
    assert sum(len(m) for m in members) == len(names) and set().union(*members) == set(names)
    assert groups == split_names("egad", reversed(names))
    fractions = [len(groups[s]) / len(names) for s in SPLIT_NAMES]
    np.testing.assert_allclose(fractions, [0.70, 0.15, 0.15], atol=0.06)
    # Regression pins: the rule must never change silently.
    assert assign_split("ycb", "002_master_chef_can") == "train"
    assert assign_split("ycb", "058_golf_ball") == "train"
    assert assign_split("ycb", "011_banana") == "val"
    assert assign_split("ycb", "065-a_cups") == "test"
    # EGAD-like: the family is the object, so the splits are the per-name ones they were.
    assert [assign_split("egad", f"egad_s0_{i:04d}") for i in range(6)] == EGAD_PINS
    assert [assign_split("primitives", n) for n in ("box_5x5x5", "sphere_r4", "cylinder_r3_h15")
            ] == ["train", "val", "test"]


def test_no_family_straddles_splits():
    """Near-copies (one family) are always in one split: a held-out object never has a
    near-copy in train."""
    from objects import PRIMITIVES, YCB_FAMILIES, object_family, ycb_names

    for set_name, names in (("ycb", ycb_names()), ("primitives", [s.name for s in PRIMITIVES]),
                            ("egad", [f"egad_s0_{i:04d}" for i in range(100)])):
        families: dict[str, set[str]] = {}
        for name in names:
            families.setdefault(object_family(set_name, name), set()).add(
                assign_split(set_name, name))
        assert all(len(splits) == 1 for splits in families.values()), (set_name, families)
    assert object_family("ycb", "065-c_cups") == object_family("ycb", "065-j_cups") == "065"
    assert {object_family("ycb", n) for n in ("050_medium_clamp", "052_extra_large_clamp")} == {
        "clamps"}
    assert object_family("primitives", "cylinder_r3_h10") == "cylinder"
    assert object_family("egad", "egad_s0_0007") == "egad_s0_0007"
    assert set(YCB_FAMILIES["clamps"]) == {"050", "051", "052"}
    # The pairs that straddled the old per-name splits are now together.
    for a, b in (("063-a_marbles", "063-b_marbles"), ("065-a_cups", "065-b_cups"),
                 ("070-a_colored_wood_blocks", "070-b_colored_wood_blocks"),
                 ("050_medium_clamp", "051_large_clamp"), ("cylinder_r3_h15", "cylinder_r3_h10")):
        set_name = "primitives" if a.startswith("cyl") else "ycb"
        assert assign_split(set_name, a) == assign_split(set_name, b)


def test_list_prints_the_splits_without_building(tmp_path):
    import csv
    import io
    import subprocess
    import sys

    from cell.paths import REPO_ROOT

    run = subprocess.run([sys.executable, str(REPO_ROOT / "apps" / "make_objects.py"), "--list",
                          "--out", str(tmp_path / "objects")], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    rows = list(csv.DictReader(io.StringIO(run.stdout)))
    assert set(rows[0]) == {"set", "name", "family", "split"}
    assert {r["set"] for r in rows} == {"ycb", "egad", "primitives"}
    assert len(rows) == 78 + 100 + 9
    row = next(r for r in rows if r["name"] == "065-d_cups")
    assert (row["family"], row["split"]) == ("065", assign_split("ycb", "065-d_cups"))
    assert not (tmp_path / "objects").exists()  # nothing built


def test_unknown_object_lists_valid_names(materialized):
    root, _ = materialized
    with pytest.raises(UnknownObjectError) as info:
        find_object("no_such_object", root)
    assert isinstance(info.value, ObjectsError)  # the root of the package's errors
    message = str(info.value)
    assert "no_such_object" in message and "058_golf_ball" in message
    with pytest.raises(UnknownObjectError):
        ycb_mesh_path("no_such_mesh")


def test_fits_hand_rule():
    hand = HandFitConfig()
    assert fits_hand(trimesh.creation.box(extents=(0.05, 0.05, 0.05)), hand)
    assert not fits_hand(trimesh.creation.box(extents=(0.017, 0.017, 0.017)), hand)
    assert not fits_hand(trimesh.creation.box(extents=(0.3, 0.3, 0.3)), hand)
    assert fits_hand(trimesh.creation.box(extents=(0.26, 0.26, 0.027)), hand)  # plate rim


def test_repair_removes_fin_faces():
    source = trimesh.load_mesh(ycb_mesh_path("005_tomato_soup_can"))
    assert not source.is_watertight
    repaired, step = repair_mesh(source)
    assert repaired.is_watertight and step == "removed_fin_faces"
    assert repaired.volume == pytest.approx(source.volume, rel=1e-3)


def test_ycb_catalogue_and_config_errors():
    assert len(ycb_names()) == 78 and all(ycb_mesh_path(n).is_file() for n in ycb_names()[:3])
    with pytest.raises(ObjectSetConfigError, match="valid: ycb, egad, primitives"):
        ObjectSetConfig(sets=("ycb", "shapenet"))
    with pytest.raises(ObjectSetConfigError):
        ObjectSetConfig(density=-1.0)
    with pytest.raises(UnknownObjectError):
        materialize_objects(ObjectSetConfig(sets=("primitives",), names=("box_1x1x1",)))


def _load_app():
    spec = importlib.util.spec_from_file_location("make_objects", REPO / "apps/make_objects.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_app_runs_and_rejects_bad_input(tmp_path, capsys):
    app = _load_app()
    assert app.main(["--sets", "shapenet", "--out", str(tmp_path)]) == 2
    assert "valid: ycb, egad, primitives" in capsys.readouterr().err
    assert (
        app.main(
            [
                "--sets",
                "primitives,egad",
                "--egad-count",
                "1",
                "--limit",
                "2",
                "--collision",
                "convex_hull",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert "manifest:" in capsys.readouterr().out
    assert {r.set_name for r in load_manifest(tmp_path)} == {"primitives", "egad"}


def test_parallel_materialization_is_byte_identical(tmp_path):
    from objects import CollisionConfig

    outputs = []
    for workers in (1, 2):
        root = tmp_path / f"w{workers}"
        config = ObjectSetConfig(
            root=root,
            sets=("egad",),
            seed=5,
            workers=workers,
            egad=EgadConfig(count=2),
            collision=CollisionConfig(method="convex_hull"),
        )
        assert materialize_objects(config).success
        meshes_and_models = [p for p in root.rglob("*") if p.suffix in (".obj", ".sdf")]
        files = {p.relative_to(root): p.read_bytes() for p in meshes_and_models}
        assert len(files) >= 6  # two objects: OBJ, SDF and at least one collision piece each
        rows = [replace(r, collision_seconds=0.0) for r in load_manifest(root)]  # timing differs
        outputs.append((files, rows))
    assert outputs[0] == outputs[1]


def test_decimated_hull_keeps_the_budget_and_stays_inside():
    """A 2 000-vertex sphere: at most the budget of its vertices, every full-hull vertex within
    the deviation a greedy inner hull reaches, and never outside the full hull; a hull already
    within budget comes back whole."""
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.04)  # 2 562 vertices
    small = decimated_hull(sphere, 200)
    assert len(small.vertices) <= 200 and small.is_watertight
    # An inner approximation: its vertices are the sphere's (trimesh: > 0 inside) ...
    assert trimesh.proximity.signed_distance(sphere, small.vertices).min() > -1e-9
    # ... and no vertex of the sphere is more than 2 mm outside it.
    assert -trimesh.proximity.signed_distance(small, sphere.vertices).min() < 0.002
    cube = trimesh.creation.box((0.05, 0.05, 0.05))
    assert len(decimated_hull(cube, 200).vertices) == 8
    tight = decimated_hull(sphere, 2000, tolerance=0.001)
    assert len(tight.vertices) < 2000  # the tolerance stopped it first
    assert -trimesh.proximity.signed_distance(tight, sphere.vertices).min() <= 0.001 + 1e-9
