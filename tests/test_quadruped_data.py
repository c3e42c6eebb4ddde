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
    assert [len(manifest["bodies"][s]) for s in ("train", "test")] == [3, 1]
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
    from zpt_lib.train import ShapeTrainConfig, load_shape_data, train_shape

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
    with pytest.raises(ValueError, match="proportion copies"):
        load_shape_data(out, proportion_copies=1)
