"""The quadruped dataset: written as the human one, read back by the same code, trains a shape decoder."""

import json

import numpy as np
import pytest

from data_gen.build import Profile, build_quadrupeds, load_character_file, summary
from zpt_lib.parts import QUADRUPED_PART_NAMES

TINY = Profile(3, 1, 1, 1, 20, 10, 3000, stylized_train=2, stylized_test=1)


@pytest.fixture(scope="module")
def quadruped_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("data") / "tiny_quadruped"
    manifest = build_quadrupeds(out, "quick", progress=False, spec=TINY, resolution=40)
    return out, manifest


def test_the_dataset_is_laid_out_as_the_human_one(quadruped_data):
    out, manifest = quadruped_data
    assert json.loads((out / "manifest.json").read_text()) == manifest
    assert manifest["category"] == "quadruped" and manifest["part_names"] == QUADRUPED_PART_NAMES
    assert [len(manifest["bodies"][s]) for s in ("train", "validation")] == [3, 1]
    assert [len(manifest["stylized"][s]) for s in ("train", "test")] == [2, 1]
    assert all((out / f).is_file() for f in manifest["files"])
    assert "quadrupeds, quick profile" in summary(manifest, out)
    animal = load_character_file(out / manifest["bodies"]["train"][0]["file"])
    assert animal.joint_names[0] == "pelvis" and animal.skin_weights.shape == (animal.n_vertices, 21)
    assert animal.meta["occupancy_inside"].any() and not animal.meta["occupancy_inside"].all()
    with np.load(out / "poses" / "train.npz") as z:
        assert z["euler"].shape[1:] == (21, 3)


def test_a_quadruped_shape_decoder_trains_on_it(quadruped_data, tmp_path):
    from zpt_lib.shape import ShapeConfig, load_shape
    from zpt_lib.train import ShapeTrainConfig, load_pose_data, load_shape_data, train_shape

    out, _ = quadruped_data
    data = load_shape_data(out, surface_points=2000, occupancy_points=2000)
    assert data.part_names == QUADRUPED_PART_NAMES and data.labelled.tolist() == [True] * 3 + [False] * 2
    assert max(p.max() for p in data.surface_parts) < len(QUADRUPED_PART_NAMES)
    config = ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2, n_parts=len(data.part_names))
    train = ShapeTrainConfig(steps=40, characters_per_step=4, occupancy_points=256, surface_points=128, log_every=5,
                             checkpoint_every=10_000, proportion_copies=0)
    record = train_shape(data, config, train, out=tmp_path / "shape_quadruped.pt", progress=False)
    assert record["losses"][-1]["total"] < record["losses"][0]["total"]
    model, codes, _ = load_shape(tmp_path / "shape_quadruped.pt")
    assert model.config.n_parts == 18 and codes.shape == (5, 8)
    with pytest.raises(ValueError, match="copies are made of human bodies"):
        load_shape_data(out, proportion_copies=1)
    with pytest.raises(ValueError, match="drawn-rest copies are made of human bodies"):
        load_pose_data(out, tmp_path / "shape_quadruped.pt", None, profile_name="quick", rest_copies=1)


def test_the_full_profile_trains_animals_with_their_own_defaults():
    from zpt_lib.train import QUADRUPED_SHAPE_STEPS, ShapeTrainConfig, shape_train_config

    animals, humans = shape_train_config("full", "quadruped"), shape_train_config("full", "human")
    assert (animals.steps, animals.proportion_copies) == (QUADRUPED_SHAPE_STEPS, 0)  # copies are of human bodies
    assert humans == ShapeTrainConfig() and humans.steps > animals.steps
    assert shape_train_config("quick", "quadruped").proportion_copies == 0


@pytest.fixture(scope="module")
def tiny_models(quadruped_data, tmp_path_factory):
    """A small quadruped shape decoder and pose field trained on the tiny dataset through the
    human code paths (``zpt train shape`` / ``zpt train pose``), in one checkpoints folder."""
    from zpt_lib.config import REPO_ROOT
    from zpt_lib.pose import PoseFieldConfig
    from zpt_lib.prior import load_prior
    from zpt_lib.shape import ShapeConfig, load_shape
    from zpt_lib.train import (
        PoseTrainConfig,
        ShapeTrainConfig,
        load_pose_data,
        load_shape_data,
        pose_eval_set,
        train_pose,
        train_shape,
    )
    from zpt_lib.ttt import save_driving_body

    out, _ = quadruped_data
    folder = tmp_path_factory.mktemp("checkpoints")
    data = load_shape_data(out, surface_points=2000, occupancy_points=2000)
    config = ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2, n_parts=len(data.part_names))
    train_shape(data, config, ShapeTrainConfig(steps=30, characters_per_step=4, occupancy_points=256, surface_points=128,
                                               checkpoint_every=10_000, proportion_copies=0),
                out=folder / "shape_quadruped.pt", progress=False)
    prior, _ = load_prior(REPO_ROOT / "checkpoints" / "pose_prior_quadruped.pt")
    shape_model, _, _ = load_shape(folder / "shape_quadruped.pt")
    pose_data = load_pose_data(out, folder / "shape_quadruped.pt", prior, profile_name="quick")
    eval_set = pose_eval_set(out, shape_model, prior, n_bodies=1, frame_stride=40, n_vertices=300)
    field_config = PoseFieldConfig(prior=prior.config.to_dict(), shape=shape_model.config.to_dict(), hidden=32,
                                   weight_layers=2, residual_layers=1, joint_hidden=16)
    cfg = PoseTrainConfig(steps=40, pairs_per_step=4, points_per_pair=128, lr=3e-3, log_every=5, eval_every=20,
                          checkpoint_every=10_000)
    record = train_pose(pose_data, prior, shape_model, field_config, cfg, out=folder / "pose_quadruped.pt",
                        eval_set=eval_set, progress=False)
    save_driving_body(folder / "driving_body_quadruped.npz", pose_data.bodies[0], pose_data.shape_codes[0])
    return folder, pose_data, record


def test_a_quadruped_pose_field_trains_on_animals(tiny_models):
    _, pose_data, record = tiny_models
    assert len(pose_data.bodies) == 3 and pose_data.bodies[0].skin_weights.shape[1] == 21
    assert pose_data.library_codes.shape[1] == 32  # the quadruped library, encoded by the quadruped prior
    # the offsets (the transfer itself) fall; the joint term is noisy over so few steps
    assert record["losses"][-1]["offsets"] < 0.8 * record["losses"][0]["offsets"]
    assert len(record["curve"]["pmd"]) == 2 and np.isfinite(record["curve"]["pmd"]).all()


def test_a_quadruped_is_posed_by_the_quadruped_models(quadruped_data, tiny_models, monkeypatch):
    from dataclasses import replace

    from zpt_lib import ttt as T
    from zpt_lib.pipeline import load_models, prepare, transfer
    from zpt_lib.ttt import TTTConfig

    out, manifest = quadruped_data
    folder, _, _ = tiny_models
    models = load_models(folder, category="quadruped")
    assert models.category == "quadruped" and models.prior.n_joints == 21
    hippo = load_character_file(out / manifest["bodies"]["validation"][0]["file"])
    prepared = prepare(hippo, models)
    assert prepared.parts.shape == (hippo.n_vertices,) and prepared.parts.max() < len(QUADRUPED_PART_NAMES)
    posed = transfer(prepared, np.zeros((2, 32), np.float32), models=models, ttt_config=TTTConfig(steps=2))
    assert posed.shape == (2, hippo.n_vertices, 3) and np.isfinite(posed).all()
    tuned_with, fine_tune = [], T.fine_tune  # with no config given, the animals' own TTT defaults
    monkeypatch.setattr(T, "fine_tune", lambda *a: tuned_with.append(a[4]) or fine_tune(*a[:4], replace(a[4], steps=1)))
    transfer(prepared, np.zeros((1, 32), np.float32), models=models)
    assert tuned_with == [TTTConfig.for_category("quadruped")] and tuned_with[0] != TTTConfig()
    from zpt_lib.checkpoints import CheckpointError

    with pytest.raises(CheckpointError, match="shape_human.pt"):
        load_models(folder, category="human")  # only the quadruped models are in this folder


def test_zpt_transfer_poses_a_real_animal_from_another(realdata, tiny_models, tmp_path, capsys):
    from zpt_lib.cli import main
    from zpt_lib.io import load_character

    folder, _, _ = tiny_models
    husky, wolf = realdata / "quaternius" / "Husky.glb", realdata / "quaternius" / "Wolf.glb"
    out = tmp_path / "husky_gallop.obj"
    args = ["transfer", str(husky), "--pose-from", str(wolf), "--clip", "AnimalArmature|Gallop", "--frame", "5",
            "--category", "quadruped", "--checkpoints", str(folder), "--ttt-steps", "1", "-o", str(out)]
    assert main(args) == 0
    assert load_character(out).n_vertices == load_character(husky).n_vertices
    # a human motion cannot pose the quadruped skeleton: a clear error, nothing written
    bad = tmp_path / "bad.obj"
    args = ["transfer", str(husky), "--pose-from", str(realdata / "cmu" / "131_01.bvh"), "--category", "quadruped",
            "--checkpoints", str(folder), "-o", str(bad)]
    assert main(args) == 3
    assert "131_01.bvh" in capsys.readouterr().err and not bad.exists()
