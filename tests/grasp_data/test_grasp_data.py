"""The training-data pipeline on one primitive: stored views are what the trial's perception
produces, stored grasps re-evaluate to their stored epsilon, follow the taxonomy rule, are
distinct and above the table; a resumed run gives the same dataset as a clean one."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from grasp_data.config import GraspSearchConfig, RenderedViewConfig
from grasp_data.grasps import upright_table_plane
from grasp_data.pipeline import ObjectTask, make_object, task_rng
from grasp_data.store import complete_objects, load_object_grasps, objects_dir
from grasp_data.views import render_view
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.grasp_io import load_grasps
from planner.hand import PlannerHand
from planner.quality import QualityConfig
from planner.sdf_grid import ObjectSdf
from planner.taxonomy import label_grasps

SEARCH = GraspSearchConfig(target=8, batch=250, max_batches=3, sa_runs=0)
VIEWS = RenderedViewConfig(count=2)
BOX = ("primitives", "box_5x5x5", "train")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("grasps")
    task = ObjectTask(*BOX, str(out), VIEWS, SEARCH, seed=3)
    summary = make_object(task)
    return task, summary, objects_dir(out, "train") / "box_5x5x5"


@pytest.fixture(scope="module")
def box_mesh():
    from station.scenario import ObjectConfig
    from trial.perception_stage import true_object_mesh

    return true_object_mesh(ObjectConfig(set="primitives", name="box_5x5x5"))


def test_views_are_the_trial_perception_of_the_twin(made):
    from models.shape_completion.baselines import make_completer
    from station.scenario import ObjectConfig, Scenario
    from trial.setup import ObjectChoice

    task, summary, folder = made
    assert summary["views_ok"] == 2
    with np.load(folder / "views.npz") as v:
        crop, ok, X_WC, X_WO = v["crop"], v["ok"], v["X_WC"], v["X_WO"]
        mask = np.unpackbits(v["mask"], axis=-1)[..., :int(v["mask_shape"][1])].astype(bool)
        points, offsets = v["points"], v["points_offset"]
    assert ok.all() and crop.shape == (2, 256, 256, 4)
    # The same seed renders the same first view through render_view (perception's code path).
    base = Scenario()
    base.object = ObjectConfig(set="primitives", name="box_5x5x5")
    again = render_view(base, ObjectChoice(*BOX), make_completer(), task_rng(3, "box_5x5x5/views"),
                        VIEWS)
    np.testing.assert_allclose(crop[0].astype(float), np.nan_to_num(again.crop, posinf=0.0),
                               atol=2e-3)
    assert np.array_equal(mask[0], again.mask)
    np.testing.assert_allclose(X_WC[0], again.X_WC)
    np.testing.assert_allclose(X_WO[0], again.X_WO)
    np.testing.assert_allclose(points[offsets[0]:offsets[1]], again.points_W, atol=1e-6)
    # The object's true position is where the segmented points are.
    assert np.linalg.norm(points[offsets[0]:offsets[1]].mean(0) - X_WO[0][:3, 3]) < 0.03


def test_grasps_reevaluate_to_their_stored_epsilon(made, box_mesh):
    _, summary, folder = made
    g = load_object_grasps(folder)
    assert 1 <= len(g["epsilon"]) == summary["grasps"]
    hand = PlannerHand()
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(box_mesh))
    plane = upright_table_plane(box_mesh.vertices)
    raised = plane - np.array([0, 0, 0, SEARCH.table_clearance])
    config = EvaluationConfig(close_hand=True, quality=QualityConfig(mu=SEARCH.mu))
    ev = evaluate_grasps(hand, info, g["X_OH"], g["q_pregrasp"], config, raised)
    np.testing.assert_allclose(ev.epsilon, g["epsilon"], rtol=EPSILON_RTOL, atol=1e-12)
    np.testing.assert_allclose(ev.q, g["q"], atol=1e-12)
    assert ev.force_closure.all()
    assert np.all(ev.interpenetration_cm3 <= SEARCH.max_interpenetration_cm3)
    surface = hand.surface_points(hand.link_poses(g["X_OH"], g["q"]))
    assert (surface @ plane[:3] + plane[3]).min() > 0.0
    # Labels follow the rule; the grasp file says the same and loads.
    assert np.array_equal(label_grasps(g["q"], g["palm_contact"]), g["grasp_class"])
    grasp_set = load_grasps(folder / "grasps.json")
    assert [x.grasp_class for x in grasp_set.grasps] == g["grasp_class"].tolist()
    assert json.loads((folder / "object.json").read_text())["class_vector"] == \
        np.isin(np.arange(7), g["grasp_class"]).astype(int).tolist()


def test_the_summary_and_card_say_what_the_grasps_look_like(made, box_mesh):
    from grasp_data.card import pooled_shapes, shape_lines
    from planner.grasp_stats import approach_kind, palm_gap

    _, summary, folder = made
    g = load_object_grasps(folder)
    kinds = approach_kind(g["X_OH"], [0, 0, 1])
    assert summary["approach_counts"] == {"above": int(np.sum(kinds == 0)),
                                          "side": int(np.sum(kinds == 1)),
                                          "below": int(np.sum(kinds == 2))}
    assert summary["palm_contacts"] == int(np.sum(g["palm_contact"]))
    gaps = palm_gap(PlannerHand(), ObjectSdf.from_mesh(box_mesh), g["X_OH"], g["q"])
    np.testing.assert_allclose(summary["palm_gaps_mm"], gaps * 1e3, atol=0.06)
    pooled = pooled_shapes([summary, summary])
    assert pooled["n"] == 2 * len(g["X_OH"])
    assert pooled["from_above"] + pooled["from_side"] + pooled["from_below"] == \
        pytest.approx(1.0)
    assert pooled["palm_gap_m"]["q50"] == pytest.approx(np.median(gaps), abs=1e-4)
    text = "\n".join(shape_lines([summary]))
    assert "from the side" in text and "palm contact" in text
    assert shape_lines([{"name": "old"}]) == \
        ["- grasp shapes: not recorded (data made before they were)"]


def test_kept_grasps_are_distinct(made):
    g = load_object_grasps(made[2])
    X = g["X_OH"]
    for i in range(len(X)):
        for j in range(i):
            far = np.linalg.norm(X[i, :3, 3] - X[j, :3, 3]) >= SEARCH.min_translation
            cos = (np.trace(X[i, :3, :3].T @ X[j, :3, :3]) - 1) / 2
            turned = np.degrees(np.arccos(np.clip(cos, -1, 1))) >= SEARCH.min_rotation_deg
            assert far or turned


def test_no_class_holds_more_than_its_share(box_mesh):
    """Without the cap one class takes more than a quarter of the box's sampled grasps; with
    a cap of a quarter none does (symmetric copies have a cap of their own)."""
    from dataclasses import replace

    from grasp_data.grasps import SOURCES, find_object_grasps

    hand = PlannerHand()
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(box_mesh))
    counts = {}
    for share in (1.0, 0.25):
        config = replace(SEARCH, max_class_share=share, symmetry_copies=0)
        g = find_object_grasps(hand, info, box_mesh, config, np.random.default_rng(5))
        counts[share] = np.bincount(g.grasp_class[g.source == SOURCES.index("sampler")],
                                    minlength=7)
    cap = int(np.ceil(0.25 * SEARCH.target))
    assert counts[1.0].max() > cap
    assert counts[0.25].max() <= cap and counts[0.25].sum() >= cap


def test_distinct_caps_each_class_and_a_capped_grasp_keeps_none_out():
    from grasp_data.grasps import distinct

    X = np.tile(np.eye(4), (4, 1, 1))
    X[:, 0, 3] = [0.0, 0.002, 0.05, 0.1]  # grasps 0 and 1 are near copies
    labels = np.array([2, 5, 2, 2])
    held = np.zeros(7, int)
    kept = distinct(X, np.arange(4), SEARCH, labels=labels, held=held, cap=2)
    assert kept == [0, 2] and held[2] == 2  # grasp 1 is a copy of 0; grasp 3's class is full
    held = np.array([0, 0, 2, 0, 0, 0, 0])  # class 2 already full: grasp 0 is passed over
    assert distinct(X, np.arange(4), SEARCH, labels=labels, held=held, cap=2) == [1]


def _app(args):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "apps"))
    import make_grasp_data

    return make_grasp_data.main(args)


def _arrays(folder: Path) -> dict:
    out = {}
    for name in ("grasps.npz", "views.npz"):
        with np.load(folder / name) as data:
            out.update({f"{name}:{k}": data[k] for k in data.files})
    return out


EPSILON_RTOL = 1e-7
"""Epsilon is the radius of a qhull hull of the contact wrenches, and qhull's facet merging
turns 1 ulp of input into up to 1.7e-8 relative change of it (measured): it is compared
relatively."""


def _assert_same_arrays(a: dict, b: dict) -> None:
    """Same keys; floats to the last bits (numba's freshly compiled kernels and the same kernels
    loaded from its cache, and numpy's reductions on differently aligned arrays, can round
    differently: 1 ulp of q measured), epsilon to EPSILON_RTOL, everything else exactly."""
    assert a.keys() == b.keys()
    for key in a:
        if key.endswith("epsilon"):
            np.testing.assert_allclose(a[key], b[key], rtol=EPSILON_RTOL, atol=1e-12,
                                       err_msg=key)
        elif a[key].dtype.kind == "f":
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-12, err_msg=key)
        else:
            assert np.array_equal(a[key], b[key]), key


def test_resume_after_a_partial_run_equals_a_clean_run(tmp_path, capsys):
    args = ["--split", "train", "--sets", "primitives", "--views", "1", "--grasps", "3",
            "--sa-runs", "0", "--workers", "1", "--seed", "5"]
    clean = tmp_path / "clean"
    assert _app([*args, "--objects", "box_5x5x5,box_6x6x12", "--out", str(clean)]) == 0
    partial = tmp_path / "partial"
    assert _app([*args, "--objects", "box_5x5x5", "--out", str(partial)]) == 0
    # A killed run leaves a temporary folder; it is not an object and is cleaned up.
    (objects_dir(partial, "train") / ".box_6x6x12.tmp123").mkdir()
    assert complete_objects(partial, "train") == ["box_5x5x5"]
    assert _app([*args, "--objects", "box_5x5x5,box_6x6x12", "--out", str(partial)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert _app([*args, "--objects", "box_5x5x5,box_6x6x12", "--out", str(partial),
                 "--resume"]) == 0
    assert complete_objects(partial, "train") == complete_objects(clean, "train")
    assert not list(objects_dir(partial, "train").glob(".*"))
    for name in complete_objects(clean, "train"):
        a = _arrays(objects_dir(clean, "train") / name)
        b = _arrays(objects_dir(partial, "train") / name)
        _assert_same_arrays(a, b)
    index = json.loads((partial / "train" / "index.json").read_text())["rows"]
    assert {r["object"] for r in index} == {"box_5x5x5", "box_6x6x12"}
    assert (partial / "README.md").is_file() and (partial / "class_histogram.png").is_file()
    # Both runs that made objects are on the card, with their wall times (the refused one not).
    runs = json.loads((partial / "train" / "runs.json").read_text())
    assert [r["made"] for r in runs] == [1, 1]
    assert "all 2 runs" in (partial / "README.md").read_text()


def test_bad_options_stop_before_any_work(tmp_path, capsys):
    base = ["--split", "train", "--sets", "primitives", "--out", str(tmp_path)]
    assert _app([*base, "--objects", "no_such_object"]) == 2
    assert "unknown object" in capsys.readouterr().err
    assert _app([*base, "--objects", "sphere_r3"]) == 2  # a val object in the train split
    assert "not in split" in capsys.readouterr().err
    assert _app([*base, "--views", "0"]) == 2
    assert not any(tmp_path.iterdir())


def test_ray_tasks_make_the_same_object_as_local_processes(tmp_path):
    pytest.importorskip("ray")
    from grasp_data.pipeline import run_tasks

    search = GraspSearchConfig(target=3, batch=200, max_batches=2, sa_runs=0)
    tasks = [ObjectTask(*BOX, str(tmp_path / where), RenderedViewConfig(count=1), search, seed=9)
             for where in ("local", "ray")]
    local = run_tasks(tasks[:1], workers=1)
    remote = run_tasks(tasks[1:], workers=1, ray_address="local")
    assert "error" not in remote[0], remote[0]
    assert remote[0]["grasps"] == local[0]["grasps"]
    a = _arrays(objects_dir(tmp_path / "local", "train") / "box_5x5x5")
    b = _arrays(objects_dir(tmp_path / "ray", "train") / "box_5x5x5")
    _assert_same_arrays(a, b)


def test_a_killed_run_keeps_its_wall_time_on_the_card(tmp_path):
    from grasp_data.card import _runs_line, load_runs, record_run

    # The app updates its run's entry after every object; a kill leaves the last update.
    record_run(tmp_path, "train", "apps/make_grasp_data.py --split train", 60.0, 1, 0, "a",
               finished=False)
    record_run(tmp_path, "train", "apps/make_grasp_data.py --split train", 125.0, 2, 0, "a",
               finished=False)
    record_run(tmp_path, "train", "apps/make_grasp_data.py --resume", 30.0, 1, 0, "b")
    runs = load_runs(tmp_path, "train")
    assert [(r["id"], r["wall_s"], r["made"]) for r in runs] == [("a", 125.0, 2), ("b", 30.0, 1)]
    line = _runs_line(runs)
    assert "all 2 runs: 2.6 min" in line and "(2 made, 0 failed, stopped before its end)" in line
