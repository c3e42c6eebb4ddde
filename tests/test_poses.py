import numpy as np
import pytest

from data_gen import poses as P

REQUIRED = {"walk", "run", "jump", "wave", "reach", "squat", "kick", "sit", "bow", "dance"}


def test_motion_library_has_the_required_motions():
    assert REQUIRED <= set(P.MOTIONS)


@pytest.mark.parametrize("motion", sorted(REQUIRED))
def test_clips_are_within_limits_deterministic_and_move(motion):
    a, b = P.make_clip(motion, 3), P.make_clip(motion, 3)
    assert np.array_equal(a.euler, b.euler)
    assert P.within_limits(a.euler)
    assert a.euler.shape == (a.n_frames, P.J, 3) and a.n_frames >= 60
    assert np.ptp(a.euler, axis=0).max() > 20  # something actually moves
    assert not np.array_equal(P.make_clip(motion, 4).euler, a.euler)


def test_train_and_test_clips_use_disjoint_seeds():
    assert not set(P.clip_seeds("train", 50)) & set(P.clip_seeds("test", 50))
    splits = [set(P.clip_seeds(split, 500)) for split in ("train", "validation", "test")]
    assert all(not a & b for i, a in enumerate(splits) for b in splits[i + 1:])


def test_random_poses_within_limits():
    poses = P.random_pose(np.random.default_rng(0), 100)
    assert poses.shape == (100, P.J, 3) and P.within_limits(poses)


def test_limits_are_mirror_symmetric():
    lim = P.JOINT_LIMITS
    left, right = P.JOINT_NAMES.index("LeftArm"), P.JOINT_NAMES.index("RightArm")
    assert np.allclose(lim[left, 0], lim[right, 0])
    assert np.allclose(lim[left, 1], -lim[right, 1][::-1])


def test_unknown_motion_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown motion"):
        P.make_clip("moonwalk", 0)


def test_clip_rotations_are_rotations():
    r = P.make_clip("walk", 0).rotations()
    eye = r @ r.transpose(-1, -2)
    assert np.allclose(eye.numpy(), np.eye(3), atol=1e-6)


def test_mirror_pose_exercise_check(bodies, capsys):
    from data_gen.exercises import check_mirror_pose

    check_mirror_pose(P.mirror_pose, bodies[0])
    assert capsys.readouterr().out.startswith("Correct!")
    check_mirror_pose(lambda e: e, bodies[0])  # "mirroring" by doing nothing must fail
    assert capsys.readouterr().out.startswith("Not yet")
