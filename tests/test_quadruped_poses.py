"""The quadruped motion library: within the limits, deterministic, gaits with their footfall order."""

import numpy as np
import pytest

from data_gen import quadruped_poses as QP
from data_gen.quadrupeds import QUADRUPED_JOINT_NAMES


def test_limits_are_mirrored_and_hold_the_standing_pose():
    lo, hi = QP.JOINT_LIMITS[..., 0], QP.JOINT_LIMITS[..., 1]
    assert np.all(lo <= 0) and np.all(hi >= 0)  # the rest (standing) pose is inside
    left, right = (QUADRUPED_JOINT_NAMES.index(f"front_{s}_upper") for s in ("left", "right"))
    assert np.allclose(QP.JOINT_LIMITS[right], np.sort(QP.JOINT_LIMITS[left] * [[1], [-1], [-1]], axis=1))


@pytest.mark.parametrize("motion", list(QP.MOTIONS))
def test_every_motion_moves_within_the_limits(motion):
    clip = QP.make_clip(motion, seed=5, n_frames=48)
    assert clip.euler.shape == (48, len(QUADRUPED_JOINT_NAMES), 3) and clip.root_offset.shape == (48, 3)
    assert QP.within_limits(clip.euler)
    assert np.ptp(clip.euler, axis=0).max() > 15  # something moves by more than style noise
    again = QP.make_clip(motion, seed=5, n_frames=48)
    assert np.array_equal(clip.euler, again.euler)
    assert not np.array_equal(clip.euler, QP.make_clip(motion, seed=6, n_frames=48).euler)


def _swing(clip, leg):
    return clip.euler[:, QUADRUPED_JOINT_NAMES.index(f"{leg}_upper"), 0]


def test_gaits_have_their_footfall_order():
    corr = lambda a, b: float(np.corrcoef(a, b)[0, 1])  # noqa: E731
    trot = QP.make_clip("trot", seed=1, n_frames=120)
    assert corr(_swing(trot, "front_left"), _swing(trot, "back_right")) > 0.9  # diagonal pairs together
    assert corr(_swing(trot, "front_left"), _swing(trot, "front_right")) < -0.9
    gallop = QP.make_clip("gallop", seed=1, n_frames=120)
    assert corr(_swing(gallop, "front_left"), _swing(gallop, "front_right")) > 0.5  # the front pair nearly together
    walk = QP.make_clip("walk", seed=1, n_frames=120)
    assert abs(corr(_swing(walk, "front_left"), _swing(walk, "back_left"))) < 0.3  # a quarter stride apart


def test_random_poses_and_unknown_motions():
    poses = QP.random_pose(np.random.default_rng(0), n=50)
    assert poses.shape == (50, len(QUADRUPED_JOINT_NAMES), 3) and QP.within_limits(poses)
    assert poses.std(0).max() > 5
    with pytest.raises(ValueError, match="unknown quadruped motion"):
        QP.make_clip("moonwalk", seed=0)


def test_mirroring_twice_gives_the_pose_back():
    pose = QP.random_pose(np.random.default_rng(1), n=4)
    mirrored = QP.mirror_pose(pose)
    assert QP.within_limits(mirrored) and not np.allclose(mirrored, pose)
    assert np.allclose(QP.mirror_pose(mirrored), pose)
    left, right = (QUADRUPED_JOINT_NAMES.index(f"back_{s}_upper") for s in ("left", "right"))
    assert np.allclose(mirrored[:, right], pose[:, left] * [1, -1, -1])


def test_a_quadruped_prior_trains_through_the_same_code(tmp_path):
    import torch

    from zpt_lib.prior import PriorTrainConfig, load_prior
    from zpt_lib.train import train_pose_prior

    out = tmp_path / "pose_prior_quadruped.pt"
    record = train_pose_prior(None, PriorTrainConfig(steps=60, batch=64, log_every=10), out=out,
                              profile_name="quick", progress=False, category="quadruped")
    assert record["losses"][-1]["total"] < record["losses"][0]["total"]
    prior, info = load_prior(out)
    assert prior.config.joint_names == QUADRUPED_JOINT_NAMES and info["data"]["category"] == "quadruped"
    with torch.no_grad():
        assert prior.decode(torch.zeros(2, prior.config.latent_dim)).shape == (2, len(QUADRUPED_JOINT_NAMES), 3, 3)
