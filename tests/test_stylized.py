import numpy as np
import pytest

from data_gen import clothed as C
from data_gen import stylized as S
from zpt_lib.parts import K


@pytest.fixture(scope="module")
def test_pool():
    return [S.make_stylized(S.sample_recipe(seed, "test")) for seed in S.pool_seeds("test", 8)]


def _components(character) -> int:
    import trimesh

    mesh = trimesh.Trimesh(character.vertices, character.faces, process=False)
    return len(trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(mesh.faces)),
                                                  min_len=1))


def test_test_characters_are_stylized_and_remeshed(test_pool):
    for c in test_pool:
        assert c.n_vertices != S.ANNY_VERTICES
        assert 1_000 < c.n_vertices < 40_000
        assert len(c.meta["accessories"]) >= 1
        # each accessory is its own surface: the mesh has at least 1 + (number of accessories) parts
        assert _components(c) >= 1 + len(c.meta["accessories"])
        detached = [a for a in c.meta["recipe"]["accessories"] if a["detached"]]
        assert _components(c) >= 1 + len(detached)


def test_vertex_counts_vary(test_pool):
    counts = [c.n_vertices for c in test_pool]
    assert max(counts) > 2 * min(counts)


def test_gt_parts_cover_every_vertex_and_accessories_take_their_part(test_pool):
    for c in test_pool:
        assert c.parts.shape == (c.n_vertices,) and 0 <= c.parts.min() and c.parts.max() < K
        sizes = c.meta["component_sizes"]
        start = sizes[0]
        for kind, n in zip(c.meta["accessories"], sizes[1:]):
            if kind in ("hat", "helmet", "horns", "ears", "hair", "crown", "antlers"):
                assert (c.parts[start:start + n] == 5).all(), kind  # they belong to the head
            start += n


def test_posing_with_the_gt_rig_at_rest_is_the_identity(test_pool):
    from zpt_lib.skeleton import pose_character

    for c in test_pool[:4]:
        eye = np.tile(np.eye(3), (len(c.joint_names), 1, 1))
        assert np.abs(pose_character(c, eye) - c.vertices).max() < 1e-5
        assert np.allclose(c.skin_weights.sum(1), 1, atol=1e-4)


def test_gt_rig_moves_accessories_with_their_bone(test_pool):
    from data_gen.poses import JOINT_NAMES, J, euler_to_rotmat
    from zpt_lib.skeleton import pose_character

    euler = np.zeros((J, 3))
    euler[JOINT_NAMES.index("Head")] = [0, 40, 0]  # turn the head
    for c in test_pool:
        sizes = c.meta["component_sizes"]
        posed = pose_character(c, euler_to_rotmat(euler))
        start = sizes[0]
        for kind, n in zip(c.meta["accessories"], sizes[1:]):
            moved = np.linalg.norm(posed[start:start + n] - c.vertices[start:start + n], axis=1)
            if kind in ("hat", "crown", "horns", "antlers"):
                assert moved.max() > 0.005, kind
            if kind in ("sword", "staff", "shield"):
                assert moved.max() < 1e-6, kind  # the hands did not move
            start += n


def test_pools_share_no_seed_and_unseen_kinds_stay_out_of_training():
    train = S.pool_seeds("train", 300)
    test = S.pool_seeds("test", 40)
    assert not set(train) & set(test)
    pools = [set(S.pool_seeds(pool, S.POOL_SIZE)) for pool in S.POOL_SEEDS]
    assert all(not a & b for i, a in enumerate(pools) for b in pools[i + 1:])
    validation = S.pool_seeds("validation", 20)
    assert not {a["kind"] for s in validation for a in S.sample_recipe(s, "validation").accessories} & set(S.TEST_ONLY_KINDS)
    train_kinds = {a["kind"] for s in train for a in S.sample_recipe(s, "train").accessories}
    test_kinds = {a["kind"] for s in test for a in S.sample_recipe(s, "test").accessories}
    assert not train_kinds & set(S.TEST_ONLY_KINDS)
    assert len(test_kinds & set(S.TEST_ONLY_KINDS)) >= 2
    from data_gen.build import TRAIN_BODY_SEED, VALIDATION_BODY_SEED

    assert not set(train + test) & set(range(TRAIN_BODY_SEED, VALIDATION_BODY_SEED + 1000))


def test_recipes_are_deterministic_and_pools_checked():
    assert S.sample_recipe(5, "train").to_dict() == S.sample_recipe(5, "train").to_dict()
    with pytest.raises(ValueError, match="pool"):
        S.sample_recipe(5, "holdout")


#: Share of garment vertices allowed inside the body at rest (armpits and crotch are the risk).
MAX_PENETRATION = 0.01


@pytest.mark.parametrize("i", range(6))
def test_clothing_does_not_pass_through_the_body(i):
    character = C.make_clothed(C.sample_clothed_recipe(C.CLOTHED_SEED + i))
    assert character.n_vertices > character.meta["n_body_vertices"]
    assert character.parts.shape == (character.n_vertices,)
    assert C.garment_penetration(character) <= MAX_PENETRATION


def test_proportioned_body_keeps_rig_and_labels(bodies):
    body = bodies[0]
    props = S.random_proportions(np.random.default_rng(3))
    c = S.proportioned_body(body, props)
    assert c.n_vertices == body.n_vertices and np.array_equal(c.parts, body.parts)
    assert np.isclose(np.ptp(c.vertices[:, 1]), 1, atol=1e-5)
    head = c.parts == 5
    ratio = np.ptp(c.vertices[head, 0]) / np.ptp(body.vertices[head, 0])
    # the head grew by its factor, then everything shrank back to height 1 (transform.scale)
    assert ratio == pytest.approx(props["head"] * c.transform.scale, rel=0.2)
