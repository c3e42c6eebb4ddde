import json

import numpy as np

from data_gen import bodies as B
from data_gen import build as D
from zpt_lib.parts import PART_NAMES, K


def test_parts_cover_every_vertex_and_every_part_is_used(bodies):
    for body in bodies:
        assert body.parts.shape == (body.n_vertices,)
        assert body.parts.min() >= 0 and body.parts.max() < K
        counts = np.bincount(body.parts, minlength=K)
        empty = [PART_NAMES[k] for k in np.flatnonzero(counts == 0)]
        assert not empty, f"{body.name}: empty parts {empty}"


def test_bodies_are_normalised_t_posed_and_skinned(bodies):
    for body in bodies:
        v = body.vertices
        assert np.isclose(v[:, 1].min(), 0, atol=1e-5) and np.isclose(v[:, 1].max(), 1, atol=1e-5)
        assert np.allclose(body.skin_weights.sum(1), 1, atol=1e-4)
        j = dict(zip(body.joint_names, body.joints))
        for side in ("Left", "Right"):  # arms horizontal: shoulder, elbow and wrist at one height
            arm = np.array([j[f"{side}Arm"], j[f"{side}ForeArm"], j[f"{side}Hand"]])
            assert np.ptp(arm[:, 1]) < 1e-3 and np.ptp(arm[:, 2]) < 1e-3
        assert j["LeftHand"][0] > 0.3 and j["RightHand"][0] < -0.3  # left is +x
        assert j["LeftToeBase"][2] > j["LeftFoot"][2]  # facing +z


def test_bodies_differ():
    a = B.make_body(B.sample_body_params(1))
    b = B.make_body(B.sample_body_params(2))
    assert np.abs(a.vertices - b.vertices).max() > 0.01


def test_train_and_validation_bodies_never_overlap():
    full = D.PROFILES["full"]
    train = {D.TRAIN_BODY_SEED + i for i in range(full.train_bodies)}
    test = {D.VALIDATION_BODY_SEED + i for i in range(full.validation_bodies)}
    assert not train & test
    train_ph = {tuple(B.sample_body_params(s).phenotypes.values()) for s in train}
    assert not train_ph & {tuple(B.sample_body_params(s).phenotypes.values()) for s in test}


TINY = D.Profile(train_bodies=2, validation_bodies=1, clips_per_motion_train=1, clips_per_motion_test=1,
                 random_poses_train=10, random_poses_test=5, occupancy_points=2000,
                 stylized_train=1, stylized_test=1, clothed_test=1)


def test_build_writes_splits_and_is_deterministic(tmp_path):
    m1 = D.build(tmp_path / "a", spec=TINY, preview=False, progress=False)
    m2 = D.build(tmp_path / "b", spec=TINY, preview=False, progress=False)
    assert m1["files"] == m2["files"]
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert len(manifest["bodies"]["train"]) == 2 and len(manifest["bodies"]["validation"]) == 1
    assert {c["motion"] for c in manifest["clips"]["test"]} >= {"walk", "run", "dance"}
    assert manifest["versions"]["anny"]
    body = D.load_character_file(tmp_path / "a" / manifest["bodies"]["train"][0]["file"])
    assert body.skin_weights.shape == (body.n_vertices, 31) and body.parts is not None
    inside = body.meta["occupancy_inside"]
    assert 0.05 < inside.mean() < 0.6
    clip = D.load_clip(tmp_path / "a" / manifest["clips"]["train"][0]["file"])
    assert clip.euler.shape[1:] == (31, 3)
    assert not (tmp_path / "a.building").exists()
    entry = manifest["stylized"]["test"][0]
    assert entry["accessories"] and entry["n_vertices"] > 0
    styl = D.load_character_file(tmp_path / "a" / entry["file"])
    assert styl.n_vertices == entry["n_vertices"] and styl.parts.max() < 20
    assert manifest["clothed"]["test"][0]["garments"]


def test_build_rejects_unknown_profile(tmp_path):
    import pytest

    with pytest.raises(ValueError, match="unknown profile"):
        D.build(tmp_path / "x", profile="huge")


def test_bad_clip_files_are_clear_errors(tmp_path):
    import pytest

    bad = tmp_path / "bad_clip.npz"
    np.savez(bad, euler=np.zeros((10, 24, 3)), root_offset=np.zeros((10, 3)), fps=30.0,
             motion="walk", seed=0)
    with pytest.raises(ValueError, match=r"bad_clip.npz.*\(frames, 31, 3\)"):
        D.load_clip(bad)
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="junk.npz: not a clip file"):
        D.load_clip(tmp_path / "junk.npz")


def test_unknown_bones_are_listed():
    import pytest

    from zpt_lib.parts import parts_from_weights

    with pytest.raises(KeyError, match="mixamorig:Hips, Tail"):
        parts_from_weights(np.ones((3, 2)) / 2, ["mixamorig:Hips", "Tail"])


def test_pairs_on_the_fly_follow_the_posed_mesh(bodies):
    from data_gen.pairs import sample_pairs
    from data_gen.poses import make_clip

    pool = make_clip("kick", 0).euler
    pairs = sample_pairs(bodies[:2], pool, n_pairs=3, n_points=500, rng=np.random.default_rng(0))
    assert pairs.rest.shape == pairs.posed.shape == (3, 500, 3)
    assert np.abs(pairs.offsets).max() > 0.05  # the pose moved something
    still = sample_pairs(bodies[:1], np.zeros((1, 31, 3)), 1, 200, np.random.default_rng(1))
    assert np.abs(still.offsets).max() < 1e-5  # rest pose: zero offsets
    # every rest point lies on its body's surface: the nearest vertex is close
    body = bodies[pairs.body_index[0]]
    d = np.linalg.norm(pairs.rest[0][:, None] - body.vertices[None, ::7], axis=-1).min(1)
    assert np.median(d) < 0.02
