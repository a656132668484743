"""Made grasp data as Multi-FinGAN's training set, and training on it: the CSV log, the
checkpoint with its record, and a resumed run that equals an uninterrupted one."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch

from grasp_data.config import GraspSearchConfig, RenderedViewConfig
from grasp_data.pipeline import ObjectTask, make_object
from grasp_data.store import build_index
from grasp_data.training_set import VOLUME_FILE, load_training_set
from grasp_data.validation import multifingan_validator
from models.multifingan import MultiFinGan, MultiFinGanConfig, TrainingConfig, train

SEARCH = GraspSearchConfig(target=8, batch=250, max_batches=3, sa_runs=0)


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    out = tmp_path_factory.mktemp("grasps")
    make_object(ObjectTask("primitives", "box_5x5x5", "train", str(out),
                           RenderedViewConfig(count=2), SEARCH, seed=3))
    build_index(out, "train")
    return out


def test_training_set_holds_views_in_their_frames(data_root):
    data = load_training_set(data_root, "train")
    assert data.names == ["box_5x5x5"] and data.num_views == 2
    assert data.images.shape == (2, 5, 256, 256) and data.images.dtype == torch.float16
    assert (data_root / "train" / "objects" / "box_5x5x5" / VOLUME_FILE).is_file()
    # V has the camera's axes at the estimated centre, which is near the true object's origin
    # (the box's centroid): X_OV's rotation is orthonormal and its translation small.
    R = data.X_OV[:, :3, :3].numpy()
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (2, 1, 1)),
                               atol=1e-9)
    assert np.all(np.linalg.norm(data.X_OV[:, :3, 3].numpy(), axis=1) < 0.01)
    assert np.all(data.centre_C[:, 2].numpy() > 0.3)  # in front of the camera
    # Every stored grasp of the box is near it: its palm within reach of the surface.
    d = data.volumes.distance(data.grasp_X_OH[:, :3, 3].float()[None])[0]
    assert torch.all(d < 0.2) and len(data.grasp_q) >= 1
    assert data.class_vector.shape == (1, 7) and data.class_vector.sum() >= 1


def _config(epochs: int) -> MultiFinGanConfig:
    return MultiFinGanConfig(training=TrainingConfig(
        epochs=epochs, constant_epochs=1, batch_size=2, generator_every=1, val_objects=1,
        val_grasps=8))


def test_training_logs_every_loss_and_resumes_exactly(data_root, tmp_path):
    data = load_training_set(data_root, "train")
    whole = MultiFinGan(_config(2))
    record = train(whole, data, multifingan_validator(data), tmp_path / "a.pt",
                   tmp_path / "a.csv")
    assert record["epochs_run"] == 2
    rows = list(csv.DictReader((tmp_path / "a.csv").open()))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    for key in ("classification", "critic", "gradient_penalty", "contact", "interpenetration",
                "orientation", "adversarial_g", "val_top_epsilon", "val_force_closure"):
        assert rows[0][key] not in ("", None), key
    assert float(rows[1]["lr"]) < float(rows[0]["lr"])  # linear decay after constant_epochs
    first = MultiFinGan(_config(1))
    train(first, data, multifingan_validator(data), tmp_path / "b.pt", tmp_path / "b.csv")
    resumed = MultiFinGan(_config(2))
    train(resumed, data, multifingan_validator(data), tmp_path / "b.pt", tmp_path / "b.csv",
          resume=True)
    for (name, a), (_, b) in zip(whole.net.state_dict().items(),
                                 resumed.net.state_dict().items(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6, msg=name)
    assert (tmp_path / "b.csv").read_text() .count("\n") == 3


def test_a_loss_switched_off_does_not_train_its_term(data_root, tmp_path):
    data = load_training_set(data_root, "train")
    config = _config(1)
    off = MultiFinGanConfig(network=config.network, refinement=config.refinement,
                            losses=type(config.losses)(adversarial=0.0, gradient_penalty=0.0),
                            training=config.training)
    model = MultiFinGan(off)
    before = {k: v.clone() for k, v in model.net.discriminator.state_dict().items()}
    train(model, data, None, tmp_path / "s.pt", tmp_path / "s.csv")
    for k, v in model.net.discriminator.state_dict().items():
        assert torch.equal(v, before[k]), k  # no critic steps without the adversarial loss


def test_app_trains_writes_checkpoint_and_record_and_refuses_bad_input(data_root, tmp_path,
                                                                        capsys):
    import apps.train_multifingan as app
    out = tmp_path / "m.pt"
    base = ["--data", str(data_root), "--val-split", "train", "--val-objects", "1",
            "--val-grasps", "8", "--batch-size", "2", "--out", str(out),
            "--state", str(tmp_path / "state.pt"), "--csv", str(tmp_path / "log.csv")]
    assert app.main([*base, "--epochs", "1"]) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["epochs_run"] == 1 and record["train_data"]["views"] == 2
    assert "apps/train_multifingan.py" in record["command"]
    assert MultiFinGan.load(out).record["epochs_run"] == 1
    assert app.main([*base, "--epochs", "1"]) == 2  # the state exists: --resume or delete
    assert "--resume" in capsys.readouterr().err
    # Without the state (a fresh clone) --resume goes on from the checkpoint's weights.
    fresh = [*base[:-4], "--state", str(tmp_path / "none.pt"), "--csv", str(tmp_path / "b.csv")]
    assert app.main([*fresh, "--epochs", "2", "--resume"]) == 0
    assert [r["epoch"] for r in MultiFinGan.load(out).record["epochs"]] == [1, 2]
    # The record keeps both runs' commands, each with the epochs done after it.
    runs = json.loads(out.with_suffix(".json").read_text())["runs"]
    assert [r["epochs_after"] for r in runs] == [1, 2]
    assert "--resume" not in runs[0]["command"] and "--resume" in runs[1]["command"]
    assert "* Runs: " in out.with_suffix(".md").read_text()
    nothing = [*fresh[:fresh.index("--out")], "--out", str(tmp_path / "no.pt"),
               "--state", str(tmp_path / "none2.pt")]
    assert app.main([*nothing, "--resume"]) == 2
    assert app.main(["--data", str(tmp_path / "nothing"), "--state",
                     str(tmp_path / "no_state.pt")]) == 2
    assert "make_grasp_data" in capsys.readouterr().err


def test_the_untrained_checkpoint_is_the_seeded_start_of_training(data_root, tmp_path, capsys):
    import apps.train_multifingan as app
    base = ["--data", str(data_root), "--val-split", "train", "--val-objects", "1",
            "--val-grasps", "8", "--batch-size", "2", "--state", str(tmp_path / "state.pt"),
            "--csv", str(tmp_path / "log.csv")]
    untrained_path, trained_path = tmp_path / "u.pt", tmp_path / "t.pt"
    assert app.main([*base, "--untrained", "--out", str(untrained_path)]) == 0
    untrained = MultiFinGan.load(untrained_path)
    assert untrained.record["untrained"] and untrained.record["epochs_run"] == 0
    assert len(untrained.contact_index) > 0
    assert not (tmp_path / "state.pt").exists()  # no training state: nothing to resume
    start = MultiFinGan(untrained.config)  # the seeded initial weights, stored in half
    for name, value in start.net.state_dict().items():
        stored = untrained.net.state_dict()[name]
        torch.testing.assert_close(stored, value.half().to(value.dtype), msg=name)
    assert app.main([*base, "--epochs", "1", "--out", str(trained_path)]) == 0
    trained = MultiFinGan.load(trained_path)
    # The trained record starts from the same epoch-0 validation, and its weights moved.
    initial = trained.record["untrained_validation"]
    assert initial is not None and initial.keys() == untrained.record["untrained_validation"].keys()
    for key, value in untrained.record["untrained_validation"].items():
        assert initial[key] == pytest.approx(value, rel=1e-3, abs=1e-6), key
    assert "| 0 (untrained) |" in trained_path.with_suffix(".md").read_text()
    assert any(not torch.equal(a, b) for a, b in zip(
        trained.net.state_dict().values(), untrained.net.state_dict().values(), strict=True))
    assert app.main([*base, "--untrained", "--resume", "--out", str(untrained_path)]) == 2
    assert "--untrained writes a fresh network" in capsys.readouterr().err


def test_a_stop_drops_the_unfinished_epoch(data_root, tmp_path):
    data = load_training_set(data_root, "train")
    one = MultiFinGan(_config(1))
    train(one, data, None, tmp_path / "one.pt", tmp_path / "one.csv")
    calls = []

    def stop_in_epoch_two() -> bool:  # one batch per epoch here: the second call is epoch 2's
        calls.append(1)
        return len(calls) == 2

    stopped = MultiFinGan(_config(3))
    record = train(stopped, data, None, tmp_path / "s.pt", tmp_path / "s.csv",
                   should_stop=stop_in_epoch_two)
    assert record["stopped"] and record["epochs_run"] == 1 and len(calls) == 2
    for (name, a), (_, b) in zip(one.net.state_dict().items(),
                                 stopped.net.state_dict().items(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6, msg=name)  # epoch 2's batch undone


def test_an_object_without_grasps_gets_no_views_and_is_left_out(data_root, tmp_path):
    import shutil

    out = tmp_path / "grasps"
    shutil.copytree(data_root, out)
    nothing = GraspSearchConfig(target=8, batch=250, max_batches=0, sa_runs=0)
    summary = make_object(ObjectTask("primitives", "cylinder_r3_h15", "train", str(out),
                                     RenderedViewConfig(count=2), nothing, seed=3))
    assert summary["grasps"] == 0 and summary["views"] == 0  # none rendered
    build_index(out, "train")
    data = load_training_set(out, "train")
    assert data.names == ["box_5x5x5"] and data.num_views == 2
