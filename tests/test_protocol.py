"""The honest protocol: what trains the models, watches their training and chooses their settings
never reads a test pool, a test clip or the real suite's files. Only ``zpt eval`` does.

Every way into test data is closed while those steps run: the test seed ranges of every generator
(characters, clothed humans, animals, clips), the evaluation's own loaders, the dataset's test
files and the developer set's rigged characters. The steps then run for real (tiny sizes): a read
of test data anywhere in them fails the test with what was read.
"""

import contextlib
from pathlib import Path

import numpy as np
import pytest

from data_gen import build as D

TINY = D.Profile(train_bodies=2, validation_bodies=1, clips_per_motion_train=1, clips_per_motion_test=1,
                 random_poses_train=20, random_poses_test=5, occupancy_points=2000,
                 stylized_train=2, stylized_test=1, clothed_test=1)


class TestDataRead(AssertionError):
    __test__ = False  # an exception, not a test class


@contextlib.contextmanager
def forbid_test_data(monkeypatch):
    """Within the block, any read of test data raises :class:`TestDataRead` naming it."""
    from data_gen import clothed, game, poses, quadruped_poses, quadrupeds, stylized, stylized_quadrupeds
    from zpt_lib import evaluate, io
    from zpt_lib.config import REALDATA
    from zpt_lib.train import REAL_SHAPE_TRAINING

    def refuse_pool(module, name, position):
        original = getattr(module, name)

        def guarded(*args, **kwargs):
            pool = args[position] if len(args) > position else kwargs.get("pool", kwargs.get("split"))
            if pool == "test":
                raise TestDataRead(f"{module.__name__}.{name}(..., 'test')")
            return original(*args, **kwargs)

        monkeypatch.setattr(module, name, guarded)

    def refuse(module, name):
        def guarded(*args, **kwargs):
            raise TestDataRead(f"{module.__name__}.{name}{args}")

        monkeypatch.setattr(module, name, guarded)

    for module in (poses, quadruped_poses):
        refuse_pool(module, "clip_seeds", 0)
    refuse_pool(stylized, "pool_seeds", 0)
    refuse_pool(stylized, "sample_recipe", 1)
    refuse_pool(game, "pool_seeds", 0)
    refuse_pool(game, "sample_game_recipe", 1)
    refuse_pool(game, "suited_pool_seeds", 0)
    refuse_pool(game, "sample_suited_recipe", 1)
    refuse_pool(quadrupeds, "quadruped_pool_seeds", 0)
    refuse_pool(quadrupeds, "sample_quadruped_params", 1)
    refuse_pool(stylized_quadrupeds, "quadruped_recipe_seeds", 0)
    refuse_pool(stylized_quadrupeds, "sample_quadruped_recipe", 1)
    refuse_pool(clothed, "clothed_pool_seeds", 0)
    original_recipe = clothed.sample_clothed_recipe

    def clothed_recipe(seed, *args, **kwargs):  # a test seed, however it was come by
        if clothed.clothed_pool_of(seed) == "test":
            raise TestDataRead(f"data_gen.clothed.sample_clothed_recipe({seed})")
        return original_recipe(seed, *args, **kwargs)

    monkeypatch.setattr(clothed, "sample_clothed_recipe", clothed_recipe)
    for name in ("evaluation_characters", "evaluation_poses", "real_characters", "evaluate"):
        refuse(evaluate, name)

    def refuse_paths(module, name):
        original = getattr(module, name)

        def guarded(path, *args, **kwargs):
            where = Path(str(path)).resolve()
            kept_for_training = {(REALDATA / name).resolve() for name in REAL_SHAPE_TRAINING}
            if ((REALDATA.resolve() in where.parents and where not in kept_for_training)
                    or "test" in where.parent.parts[-2:] or where.name == "test.npz"):
                raise TestDataRead(f"{module.__name__}.{name}({path})")
            return original(path, *args, **kwargs)

        monkeypatch.setattr(module, name, guarded)

    refuse_paths(io, "load_character")
    refuse_paths(io, "read_gltf")
    refuse_paths(D, "load_character_file")
    refuse_paths(np, "load")
    yield


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    """A tiny dataset (it holds test files too, as every dataset does), built before any guard."""
    out = tmp_path_factory.mktemp("data") / "tiny"
    D.build(out, spec=TINY, preview=False, progress=False)
    return out


def test_the_guard_catches_the_evaluation(monkeypatch):
    from zpt_lib import evaluate
    from zpt_lib.config import REALDATA
    from zpt_lib.io import load_character

    with forbid_test_data(monkeypatch):
        with pytest.raises(TestDataRead, match="evaluation_characters"):
            evaluate.evaluation_characters("stylized", 1)
        with pytest.raises(TestDataRead, match="clip_seeds"):
            from zpt_lib.train import held_out_clip_poses

            held_out_clip_poses(1)  # the test clips, as zpt eval reads them
        with pytest.raises(TestDataRead, match="realdata"):
            load_character(REALDATA / "quaternius" / "KnightCharacter.glb")
        from data_gen import clothed

        with pytest.raises(TestDataRead, match="sample_clothed_recipe"):
            clothed.sample_clothed_recipe(clothed.CLOTHED_SEED + 3)  # a test seed, however it was come by
        clothed.sample_clothed_recipe(clothed.clothed_pool_seeds("validation", 1)[0])


def check_rest_copies_rebuilt(shape_data, pose_data):
    """The pose field's data rebuilds the shape data's drawn-rest copies: the shape data's surface
    samples of each lie on the rest the pose data made for that name, which is not the T-pose."""
    import igl

    rebuilt = {n: i for i, n in enumerate(pose_data.names) if "#rest" in n}
    assert rebuilt and set(rebuilt) == {n for n in shape_data.names if "#rest" in n}
    for name, i in rebuilt.items():
        rest, t_pose = pose_data.rests[i], pose_data.bodies[i]
        points = shape_data.surface_points[shape_data.names.index(name)].astype(np.float64)
        d, _, _ = igl.point_mesh_squared_distance(points, rest.vertices.astype(np.float64), rest.faces)
        assert np.sqrt(d.max()) < 1e-4, name
        assert np.abs(rest.vertices - t_pose.vertices).max() > 0.05, name


def test_training_and_watching_it_read_no_test_data(tiny_data, monkeypatch, tmp_path):
    from zpt_lib.pose import PoseFieldConfig
    from zpt_lib.prior import PriorTrainConfig
    from zpt_lib.shape import ShapeConfig, fit_character, load_shape
    from zpt_lib.train import (
        REAL_SHAPE_TRAINING,
        PoseTrainConfig,
        ShapeTrainConfig,
        load_pose_data,
        load_shape_data,
        pose_eval_set,
        train_pose,
        train_pose_prior,
        train_shape,
    )

    data_dir = tiny_data
    assert (data_dir / "stylized" / "test").is_dir()  # there to be read by mistake
    with forbid_test_data(monkeypatch):
        data = load_shape_data(data_dir, surface_points=1000, occupancy_points=1000, game_copies=1, rest_copies=1,
                               suited_copies=1, real_characters=REAL_SHAPE_TRAINING)  # the real ones kept for training, no other
        assert data.names[-1] == "realdata/" + REAL_SHAPE_TRAINING[-1] and not data.labelled[-1]
        config = ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2, n_parts=len(data.part_names))
        train_shape(data, config, ShapeTrainConfig(steps=3, characters_per_step=2, occupancy_points=128,
                                                   surface_points=64, checkpoint_every=10_000, proportion_copies=0),
                    out=tmp_path / "shape.pt", progress=False)
        prior = train_pose_prior(data_dir, PriorTrainConfig(steps=3, batch=16), profile_name="quick",
                                 progress=False)["prior"]
        shape_model, _, _ = load_shape(tmp_path / "shape.pt")
        pose_data = load_pose_data(data_dir, tmp_path / "shape.pt", prior, profile_name="quick", rest_copies=1,
                                   progress=False)
        assert any(name.endswith("#game0") for name in pose_data.names)  # rebuilt from the train pool's recipes
        assert any(name.endswith("#suited0") for name in pose_data.names)  # the suited ones likewise
        assert any(name.endswith("#game0#rest0") for name in pose_data.names)  # and the shape data's drawn rests
        assert any(name.endswith("#fitted_rest0") for name in pose_data.names)  # and drawn rests of its own
        check_rest_copies_rebuilt(data, pose_data)
        without_games = load_pose_data(data_dir, tmp_path / "shape.pt", prior, profile_name="quick", game_pairs=False,
                                       progress=False)  # the game-like copies in the shape data only
        assert without_games.names == [n for n in pose_data.names if "#game" not in n and "#fitted_rest" not in n]
        without_rests = load_pose_data(data_dir, tmp_path / "shape.pt", prior, profile_name="quick", rest_pairs=False,
                                       progress=False)  # every body at its T-pose
        assert without_rests.names == [n for n in pose_data.names if "#rest" not in n and "#fitted_rest" not in n]
        assert without_rests.rests is None
        fitted = load_pose_data(data_dir, tmp_path / "shape.pt", prior, profile_name="quick", game_pairs=False,
                                fitted_codes=True, progress=False)  # the codes as a new character gets them
        assert fitted.names == without_games.names
        assert not np.allclose(fitted.shape_codes, without_games.shape_codes)
        learnt = load_shape(tmp_path / "shape.pt")[1]
        assert np.array_equal(fitted.shape_codes[1], fit_character(shape_model, fitted.rest_of(1), init=learnt).code)
        eval_set = pose_eval_set(data_dir, shape_model, prior, n_bodies=1, frame_stride=80, n_vertices=100)
        field_config = PoseFieldConfig(prior=prior.config.to_dict(), shape=shape_model.config.to_dict(), hidden=16,
                                       weight_layers=1, residual_layers=1, joint_hidden=8)
        record = train_pose(pose_data, prior, shape_model, field_config,
                            PoseTrainConfig(steps=2, pairs_per_step=2, points_per_pair=32, eval_every=2,
                                            checkpoint_every=10_000), eval_set=eval_set, progress=False)
    assert len(record["curve"]["pmd"]) == 1 and np.isfinite(record["curve"]["pmd"]).all()


def test_choosing_settings_reads_no_test_data(monkeypatch):
    """The benchmarks that choose the fit schedule, the TTT settings, the pose-code weights, the
    clip tuning and the joint fit draw their characters and clips from the validation pools."""
    import sys

    from zpt_lib.config import REPO_ROOT

    monkeypatch.syspath_prepend(str(REPO_ROOT))
    from benchmarks import clip_tuning, game_training, joint_fit, pose_code_fit, shape_fit, ttt_sweep
    from zpt_lib.pipeline import load_models

    models = load_models()
    with forbid_test_data(monkeypatch):
        characters, rotations = ttt_sweep.validation_pairs(1, 2)
        assert characters[0].name.startswith("stylized_validation") and rotations.shape[0] == 2
        pools, rotations = game_training.validation_pools(1, 2)
        assert pools["game"][0].name.startswith("game_validation") and rotations.shape[0] == 2
        assert shape_fit.validation_poses(models)[0].shape[0] == 4
        hippos, rotations = ttt_sweep.validation_pairs(1, 2, "quadruped")  # the animals' own validation pool
        assert hippos[0].name.startswith("stylized_quadruped_validation") and rotations.shape[0] == 2
        assert shape_fit.validation_characters(1, "quadruped")[0].name == hippos[0].name
        plain, _ = ttt_sweep.validation_pairs(1, 2, "hippo")  # plain hippo bodies of the animals' validation pool
        assert plain[0].name == f"hippo_validation_{sys.modules['data_gen.quadrupeds'].QUADRUPED_SEEDS['validation']}"
        dressed, _ = ttt_sweep.validation_pairs(1, 2, "clothed")  # the clothed validation pool
        assert dressed[0].name.startswith("clothed_validation") and dressed[0].meta["kind"] == "clothed"
        game_like, _ = ttt_sweep.validation_pairs(1, 2, "game")  # the game-like validation pool
        assert game_like[0].name == pools["game"][0].name
        assert shape_fit.validation_poses(load_models(category="quadruped"), category="quadruped")[0].shape[0] == 3
        (character, motion, clip), = clip_tuning.clips(1, frames=3)
        assert character.name.startswith("stylized_validation") and clip.shape[0] == 3
        assert len(pose_code_fit.validation_poses("quadruped", 1, 2)) == 2 * len(sys.modules["data_gen.quadruped_poses"].MOTIONS)
        cases, codes = joint_fit.validation_cases(1, 2, models.prior)  # the real ones: kept for shape training
        real = ["real", *["real-rested"] * len(joint_fit.REAL_RESTS)]
        assert [c[0] for c in cases] == [*real, *real, "game", "stylized", "clothed"] and len(codes) == 2
        assert cases[-3][1].name.startswith("game_validation") and cases[-1][1].name.startswith("clothed_validation")
        (_, rested, truth, given, joints), (_, plain, plain_truth, _, plain_joints) = cases[1], cases[0]
        assert given is None  # absolute codes: the rest is estimated
        assert rested.skin_weights is None and rested.faces.shape == plain.faces.shape  # a bare mesh at an A-pose
        assert truth.shape == plain_truth.shape and joints.shape == (models.prior.n_joints, 3)
        hand = list(models.prior.config.joint_names).index("LeftHand")
        assert joints[hand, 1] < plain_joints[hand, 1] - 0.1  # its arms hang: the hand well below the T-pose's


def test_real_characters_in_training_leave_the_real_suite():
    from dataclasses import replace

    from zpt_lib import evaluate as E
    from zpt_lib.pipeline import load_models
    from zpt_lib.train import REAL_SHAPE_TRAINING, real_shape_character

    assert set(REAL_SHAPE_TRAINING) <= set(E.REAL_HUMANOIDS)
    for name in REAL_SHAPE_TRAINING:  # no clips: the real suite keeps every pair without them
        assert not E.real_characters([name])[0].meta["clips"]
        assert real_shape_character(name).skin_weights is None  # the rig is not read
    shipped = load_models()  # its decoder was fine-tuned on them (occupancy only)
    assert {f"realdata/{n}" for n in REAL_SHAPE_TRAINING} <= set(shipped.shape_training)
    assert E.real_suite(shipped) == [n for n in E.REAL_HUMANOIDS if n not in REAL_SHAPE_TRAINING]
    unseen = replace(shipped, shape_training=tuple(n for n in shipped.shape_training if not n.startswith("realdata/")))
    assert E.real_suite(unseen) == E.REAL_HUMANOIDS
    with pytest.raises(ValueError, match="real suite"):
        real_shape_character("quaternius/KnightCharacter.glb")
