"""Stylized quadrupeds: pools apart, accessories on the part they sit on, a rig that is the identity at rest."""

import numpy as np
import pytest

from data_gen import stylized_quadrupeds as SQ
from zpt_lib.parts import QUADRUPED_PART_NAMES


@pytest.fixture(scope="module")
def test_animals():
    recipes = [SQ.sample_quadruped_recipe(s, "test") for s in SQ.quadruped_recipe_seeds("test", 6)]
    return [SQ.make_stylized_quadruped(r, resolution=48) for r in recipes]


def test_pools_keep_apart():
    train = [SQ.sample_quadruped_recipe(s, "train") for s in SQ.quadruped_recipe_seeds("train", 40)]
    test = [SQ.sample_quadruped_recipe(s, "test") for s in SQ.quadruped_recipe_seeds("test", 20)]
    assert not any(k in r.accessories for r in train for k in SQ.TEST_ONLY_KINDS)
    assert any("antlers" in r.accessories for r in test)
    assert {k for r in train for k in r.accessories} == set(SQ.TRAIN_KINDS)
    assert all(r.params.species == "hippo" for r in test) and not any("hippo" in r.params.species for r in train)
    assert SQ.sample_quadruped_recipe(80_001, "train") == SQ.sample_quadruped_recipe(80_001, "train")
    validation = [SQ.sample_quadruped_recipe(s, "validation") for s in SQ.quadruped_recipe_seeds("validation", 20)]
    assert all(r.params.species == "hippo" for r in validation)  # the unseen species, as in the test pool
    assert not any(k in r.accessories for r in validation for k in SQ.TEST_ONLY_KINDS)  # antlers stay zero-shot
    seeds = {pool: set(SQ.quadruped_recipe_seeds(pool, 5_000)) for pool in SQ.STYLIZED_QUADRUPED_SEEDS}
    assert not (seeds["train"] & seeds["validation"] or seeds["validation"] & seeds["test"] or seeds["train"] & seeds["test"])
    with pytest.raises(ValueError, match="validation"):
        SQ.sample_quadruped_recipe(1, "holdout")


def test_accessories_belong_to_the_part_they_sit_on(test_animals):
    head = QUADRUPED_PART_NAMES.index("head")
    for c in test_animals:
        kinds = c.meta["accessories"]
        if "hat" in kinds or "antlers" in kinds or "horns" in kinds:
            top = c.vertices[:, 1] >= np.quantile(c.vertices[:, 1], 0.99)  # the highest vertices
            assert np.mean(c.parts[top] == head) > 0.9, (c.name, kinds)
        if len(c.meta["component_sizes"]) > 1:  # a hat or saddle: separate surfaces, skinned rigidly
            extra = c.skin_weights[c.meta["component_sizes"][0]:]
            assert np.all(extra.max(1) == 1)


def test_rig_is_identity_at_rest_and_parts_cover(test_animals):
    from zpt_lib.skeleton import pose_character

    for c in test_animals:
        assert c.parts.shape == (c.n_vertices,) and c.parts.min() >= 0 and c.parts.max() < len(QUADRUPED_PART_NAMES)
        assert np.allclose(c.skin_weights.sum(1), 1, atol=1e-5)
        rest = pose_character(c, np.broadcast_to(np.eye(3), (len(c.joint_names), 3, 3)))
        assert np.allclose(rest, c.vertices, atol=1e-5)
