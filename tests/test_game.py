import numpy as np
import pytest

from data_gen import game as G
from data_gen import stylized as S
from zpt_lib.parts import K, PART_NAMES


@pytest.fixture(scope="module")
def pools():
    return {pool: [G.make_game(G.sample_game_recipe(s, pool)) for s in G.pool_seeds(pool, 12)]
            for pool in ("train", "test")}


def _head_share(c) -> float:
    head = c.vertices[c.parts == PART_NAMES.index("head"), 1]
    return float(np.ptp(head) / np.ptp(c.vertices[:, 1]))


def test_characters_are_game_like_and_low_poly(pools):
    everyone = pools["train"] + pools["test"]
    assert all(300 < c.n_vertices < 10_000 for c in everyone)
    styles = {c.meta["recipe"]["style"] for c in everyone}
    assert {"smooth", "blocky", "mech"} <= styles
    assert max(_head_share(c) for c in everyone) > 0.3  # chibi heads
    faceted = [c for c in everyone if c.meta["recipe"]["faceted"]]
    assert faceted and all(c.n_vertices == 3 * len(c.faces) for c in faceted)  # every face its own corners


def test_gt_rig_is_whole_and_primitives_are_rigid(pools):
    from zpt_lib.skeleton import pose_character

    for c in pools["train"] + pools["test"]:
        assert c.parts.shape == (c.n_vertices,) and 0 <= c.parts.min() and c.parts.max() < K
        assert np.allclose(c.skin_weights.sum(1), 1, atol=1e-4) and c.joints.shape == (31, 3)
        if c.meta["recipe"]["style"] != "smooth":
            assert (c.skin_weights.max(1) > 0.999).all()  # a robot's plates move with one bone each
    c = pools["train"][0]
    eye = np.tile(np.eye(3), (31, 1, 1))
    assert np.abs(pose_character(c, eye) - c.vertices).max() < 1e-5


def test_held_things_move_with_the_hand():
    from data_gen.poses import JOINT_NAMES, J, euler_to_rotmat
    from zpt_lib.skeleton import pose_character

    recipe = G.sample_game_recipe(G.POOL_SEEDS["train"], "train")
    recipe.accessories = [{"kind": "great_sword", "size": 1.0}, {"kind": "big_helmet", "size": 1.0}]
    c = G.make_game(recipe)
    euler = np.zeros((J, 3))
    euler[JOINT_NAMES.index("RightForeArm")] = [0, 0, 60]
    moved = np.linalg.norm(pose_character(c, euler_to_rotmat(euler)) - c.vertices, axis=1)
    sword = c.skin_weights[:, JOINT_NAMES.index("RightHand")] > 0.999
    helmet = c.parts == PART_NAMES.index("head")
    assert sword.sum() > 20 and moved[sword].min() > 0.01
    assert moved[helmet].max() < 1e-6  # the helmet stays with the head


def test_pools_are_disjoint_and_unseen_kinds_stay_in_the_test_pool():
    seeds = [set(G.pool_seeds(pool, G.POOL_SIZE)) for pool in G.POOL_SEEDS]
    assert all(not a & b for i, a in enumerate(seeds) for b in seeds[i + 1:])
    assert not set().union(*seeds) & set(S.pool_seeds("train", S.POOL_SIZE))
    unseen = set(G.TEST_ONLY_KINDS) | set(G.TEST_ONLY_STYLES)
    for pool in ("train", "validation"):
        recipes = [G.sample_game_recipe(s, pool) for s in G.pool_seeds(pool, 200)]
        assert not {r.style for r in recipes} & unseen
        assert not {a["kind"] for r in recipes for a in r.accessories} & unseen
    test = [G.sample_game_recipe(s, "test") for s in G.pool_seeds("test", 40)]
    seen = {r.style for r in test} | {a["kind"] for r in test for a in r.accessories}
    assert unseen <= seen
    with pytest.raises(ValueError, match="pool"):
        G.sample_game_recipe(5, "holdout")


def test_recipes_and_copies_are_deterministic(bodies):
    assert G.sample_game_recipe(7, "train").to_dict() == G.sample_game_recipe(7, "train").to_dict()
    one, again = G.game_copy(bodies[0], 0, 1), G.game_copy(bodies[0], 0, 1)
    assert np.array_equal(one.vertices, again.vertices) and one.meta["kind"] == "game"
    assert not np.array_equal(one.vertices[:10], G.game_copy(bodies[0], 0, 2).vertices[:10])
    suited = G.suited_copy(bodies[0], 0, 0)
    assert np.array_equal(suited.vertices, G.suited_copy(bodies[0], 0, 0).vertices)
    assert suited.meta["recipe"]["style"] == G.SUIT_STYLE and suited.meta["recipe"]["pool"] == "train"
    copy_seeds = {G.SUITED_COPY_SEED + 16 * i + k for i in range(40) for k in range(16)}
    assert not copy_seeds & {s for pool in G.SUITED_SEEDS for s in G.suited_pool_seeds(pool, G.POOL_SIZE)}


def test_suited_characters_are_astronaut_like_and_rigged():
    from zpt_lib.skeleton import pose_character

    seeds = G.suited_pool_seeds("validation", 3)
    assert not set(seeds) & set(G.pool_seeds("validation", G.POOL_SIZE))  # a pool of its own
    for seed in seeds:
        recipe = G.sample_suited_recipe(seed, "validation")
        c = G.make_game(recipe)
        assert c.name == f"suited_validation_{seed}"
        kinds = c.meta["accessories"]
        assert recipe.style == G.SUIT_STYLE and kinds.count("cuff") == 8 and {"collar", "backpack"} <= set(kinds)
        assert np.allclose(c.skin_weights.sum(1), 1, atol=1e-4) and (c.skin_weights.max(1) > 0.999).all()
        assert c.parts.shape == (c.n_vertices,) and c.parts.max() < K
        eye = np.tile(np.eye(3), (31, 1, 1))
        assert np.abs(pose_character(c, eye) - c.vertices).max() < 1e-5
        assert _head_share(c) > 0.15  # a big head
    # the suited draws leave the game-like pools as they were: no suit, no suit accessory there
    recipes = [G.sample_game_recipe(s, pool) for pool in G.POOL_SEEDS for s in G.pool_seeds(pool, 100)]
    assert not {r.style for r in recipes} & {G.SUIT_STYLE}
    assert not {a["kind"] for r in recipes for a in r.accessories} & {"cuffs", *G.SUIT_KINDS}
    with pytest.raises(ValueError, match="pool"):
        G.sample_suited_recipe(5, "holdout")


def test_a_cuff_sits_on_its_joint_and_moves_with_its_sleeve():
    from data_gen.poses import JOINT_NAMES, J, euler_to_rotmat
    from zpt_lib.skeleton import pose_character

    c = G.make_game(G.sample_suited_recipe(G.SUITED_SEEDS["validation"], "validation"))
    forearm = c.skin_weights[:, JOINT_NAMES.index("LeftForeArm")] > 0.999
    euler = np.zeros((J, 3))
    euler[JOINT_NAMES.index("LeftArm")] = [0, 0, 60]
    moved = np.linalg.norm(pose_character(c, euler_to_rotmat(euler)) - c.vertices, axis=1)
    assert forearm.sum() > 20 and moved[forearm].min() > 0.01  # the wrist's cuff goes with the forearm
