"""The procedural quadruped: a closed surface, a rig that is the identity at rest, parts that cover it."""

import numpy as np
import pytest

from data_gen import quadrupeds as Q


@pytest.fixture(scope="module")
def animals():
    train = [Q.make_quadruped(Q.sample_quadruped_params(s, "train"), f"q{s}", resolution=56)
             for s in Q.quadruped_pool_seeds("train", 3)]
    hippo = Q.make_quadruped(Q.sample_quadruped_params(Q.quadruped_pool_seeds("test", 1)[0], "test"), "hippo",
                             resolution=56)
    return train + [hippo]


def test_skeleton_is_named_and_parents_come_first():
    assert len(Q.QUADRUPED_JOINT_NAMES) == len(set(Q.QUADRUPED_JOINT_NAMES)) == 21
    assert all(p < j for j, p in enumerate(Q.QUADRUPED_PARENTS))
    for leg in ("front_left", "front_right", "back_left", "back_right"):  # four legs of three segments
        chain = [Q.QUADRUPED_JOINT_NAMES.index(f"{leg}_{s}") for s in ("upper", "lower", "foot")]
        assert list(Q.QUADRUPED_PARENTS[chain[1:]]) == chain[:2]
    assert set(Q.QUADRUPED_BONE_TO_PART) == set(Q.QUADRUPED_JOINT_NAMES)
    assert set(Q.QUADRUPED_BONE_TO_PART.values()) == set(Q.QUADRUPED_PART_NAMES)


def test_a_closed_surface_in_the_normalised_frame(animals):
    import trimesh

    for c in animals:
        mesh = trimesh.Trimesh(c.vertices, c.faces, process=False)
        assert mesh.is_watertight and mesh.volume > 0, c.name  # closed, faces wound outward
        assert mesh.body_count == 1, c.name  # one piece: no ear tip or thin leg left as loose fragments
        assert abs(np.ptp(c.vertices[:, 1]) - 1) < 1e-4 and abs(c.vertices[:, 1].min()) < 1e-4
        head, pelvis = (c.joints[Q.QUADRUPED_JOINT_NAMES.index(n)] for n in ("head", "pelvis"))
        assert head[2] > pelvis[2]  # it faces +z


def test_rig_is_identity_at_rest_and_weights_blend(animals):
    from zpt_lib.skeleton import pose_character

    for c in animals:
        w = c.skin_weights
        assert w.shape == (c.n_vertices, 21) and np.all(w >= 0) and np.allclose(w.sum(1), 1, atol=1e-5)
        assert np.count_nonzero(w, axis=1).max() <= 4
        assert 0.02 < np.mean(w.max(1) < 0.9) < 0.6  # blended near the joints, rigid elsewhere
        rest = pose_character(c, np.broadcast_to(np.eye(3), (21, 3, 3)))
        assert np.allclose(rest, c.vertices, atol=1e-5)


def test_a_leg_rotation_moves_that_leg_only(animals):
    from scipy.spatial.transform import Rotation

    from zpt_lib.skeleton import pose_character

    c = animals[0]
    rotations = np.broadcast_to(np.eye(3), (21, 3, 3)).copy()
    rotations[Q.QUADRUPED_JOINT_NAMES.index("front_left_upper")] = Rotation.from_euler("x", -60, degrees=True).as_matrix()
    moved = np.linalg.norm(pose_character(c, rotations) - c.vertices, axis=1) > 1e-3
    leg = np.isin(c.parts, [Q.QUADRUPED_PART_NAMES.index(f"front_left_{s}") for s in ("upper_leg", "lower_leg", "foot")])
    assert moved[leg].mean() > 0.95
    assert moved[~leg].mean() < 0.05


def test_parts_cover_every_vertex_and_every_limb(animals):
    for c in animals:
        assert c.parts.shape == (c.n_vertices,) and c.parts.min() >= 0 and c.parts.max() < Q.QUADRUPED_K
        present = {Q.QUADRUPED_PART_NAMES[k] for k in np.unique(c.parts)}
        for part in ("head", "tail", "pelvis", "chest", *[f"{leg}_foot" for leg in Q._LEGS]):
            assert part in present, (c.name, part)


def test_pools_hold_their_species_and_are_deterministic():
    train = [Q.sample_quadruped_params(s, "train") for s in Q.quadruped_pool_seeds("train", 240)]
    test = [Q.sample_quadruped_params(s, "test") for s in Q.quadruped_pool_seeds("test", 5)]
    assert not any("hippo" in p.species for p in train)
    assert {s for p in train for s in p.species.split("+")} == set(Q.TRAIN_SPECIES)
    assert all(p.species == "hippo" for p in test)
    # hippos are the held-out shape. The jitter lets a few training animals reach hippo-like
    # girth (as cows and bears do in the paper's SMAL training families), but none is a hippo:
    # none has even half of its proportions inside the hippo preset's ranges, and the lightest
    # hippo is heavier than nearly all of them.
    hippo = Q.SPECIES["hippo"]
    hippo_like = lambda p: sum(lo <= getattr(p, k) <= hi for k, (lo, hi) in hippo.items())  # noqa: E731
    assert max(hippo_like(p) for p in train) < len(hippo) / 2
    assert min(hippo_like(p) for p in test) == len(hippo)
    girth = lambda p: p.torso_radius / p.leg_length  # noqa: E731
    lightest_hippo = min(girth(p) for p in test)
    assert np.mean([girth(p) >= lightest_hippo for p in train]) < 0.05
    assert Q.sample_quadruped_params(60_003, "train") == Q.sample_quadruped_params(60_003, "train")
    validation = [Q.sample_quadruped_params(s, "validation") for s in Q.quadruped_pool_seeds("validation", 5)]
    assert all(p.species == "hippo" for p in validation) and validation != test  # hippos too, other seeds
    with pytest.raises(ValueError, match="pool"):
        Q.sample_quadruped_params(1, "holdout")


@pytest.mark.parametrize("name", ["quaternius/Husky.glb", "quaternius/Wolf.glb", "khronos/Fox.glb"])
def test_real_quadrupeds_get_gt_parts_from_their_bones(realdata, name):
    from zpt_lib.io import load_character
    from zpt_lib.parts import (
        QUADRUPED_PART_NAMES,
        QUADRUPED_RIG_BONE_TO_PART,
        parts_from_weights,
        rig_bone_to_part,
    )

    c = load_character(realdata / name)
    table = rig_bone_to_part(c.joint_names, c.joint_parents, QUADRUPED_RIG_BONE_TO_PART)
    parts = parts_from_weights(c.skin_weights, c.joint_names, table, QUADRUPED_PART_NAMES)
    counts = np.bincount(parts, minlength=len(QUADRUPED_PART_NAMES))
    assert counts.sum() == c.n_vertices
    assert np.all(counts > 0), dict(zip(QUADRUPED_PART_NAMES, counts))  # every part, every leg segment found
    # the head is in front (+z) of the tail in the normalised frame, as for our animals
    head = c.vertices[parts == QUADRUPED_PART_NAMES.index("head")].mean(0)
    tail = c.vertices[parts == QUADRUPED_PART_NAMES.index("tail")].mean(0)
    assert head[2] > tail[2]
