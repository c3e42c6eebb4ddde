"""Quadruped poses from real files, and the quadruped models through the same code as the human ones."""

import numpy as np
import pytest
import torch

from zpt_lib import prior as P
from zpt_lib import retarget as R
from zpt_lib.parts import QUADRUPED_LEGS


@pytest.fixture(scope="module")
def prior():
    from zpt_lib.config import REPO_ROOT
    from zpt_lib.prior import load_prior

    return load_prior(REPO_ROOT / "checkpoints" / "pose_prior_quadruped.pt")[0]


def _held_out_rotations(n):
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.train import held_out_clip_poses

    frames = held_out_clip_poses(1, "quadruped")
    return euler_to_rotmat(frames[:: max(1, len(frames) // n)][:n]).numpy()


def test_the_skeleton_is_picked_by_our_joint_names(prior):
    assert R.skeleton_for(prior.config.joint_names) is R.QUADRUPED_SKELETON
    assert R.skeleton_for(["Hips", "LowerBack", "Head", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg", "LeftArm",
                           "LeftForeArm", "RightArm", "RightForeArm"]) is R.HUMAN_SKELETON
    with pytest.raises(ValueError, match="no retargeting skeleton"):
        R.skeleton_for(["root", "spine"])


def test_unmapped_animal_joints_are_listed():
    with pytest.raises(R.UnmappedJointsError) as err:
        R.match_joints(["root", "thigh_l", "b_Hip_01", "b_Head_05"], "cat.glb", R.QUADRUPED_SKELETON)
    message = str(err.value)
    assert "cat.glb" in message and "quadruped skeleton" in message and "thigh_l" in message
    assert "front_left_upper" in message and "khronos_fox" in message


def test_a_posed_animal_round_trips_through_retargeting(prior):
    """Our own animal, posed and handed over as a Z-up 'file' under the Fox's bone names, comes back."""
    from zpt_lib.skeleton import forward_kinematics

    cfg = prior.config
    rest = np.asarray(cfg.mean_rest_joints)
    rotations = _held_out_rotations(10)
    pos, transforms = forward_kinematics(torch.as_tensor(rotations, dtype=torch.float64), rest, cfg.parents)
    z_up = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # y -> z
    fox_names = {ours: fox for fox, ours in R.QUADRUPED_SKELETON.tables["khronos_fox"].items()}
    names = [fox_names.get(n, n) for n in cfg.joint_names]
    world = np.einsum("ab,tjbc->tjac", z_up, transforms[..., :3, :3].numpy())
    motion = R.SourceMotion("fox-named", names, np.tile(z_up, (len(rest), 1, 1)), rest @ z_up.T, world,
                            pos.numpy() @ z_up.T)
    target = R.retarget_rotations(motion, cfg.joint_names, cfg.parents, rest)
    assert target.convention == "khronos_fox"
    mapped = [j for j in cfg.active if cfg.joint_names[j] in fox_names]
    err = P.geodesic_degrees(target.rotations[:, mapped], rotations[:, mapped])
    assert err.max() < 1.0, err.max()
    codes, _ = R.code_from_motion(prior, motion, refine_steps=50)
    assert R.direction_error_degrees(prior, codes, target.bones, target.directions).mean() < 5.0


@pytest.mark.parametrize("name, clip, convention", [
    ("quaternius/Husky.glb", "AnimalArmature|Walk", "quaternius_animal"),
    ("quaternius/Wolf.glb", "AnimalArmature|Gallop", "quaternius_animal"),
    ("khronos/Fox.glb", "Walk", "khronos_fox"),
])
def test_real_animal_clips_map_to_our_skeleton(prior, realdata, name, clip, convention):
    from zpt_lib.io import read_gltf

    rig = read_gltf(realdata / name)
    motion = R.motion_from_gltf(rig, clip, rig.frame_times(clip)[::6])
    codes, target = R.code_from_motion(prior, motion)
    assert target.convention == convention and codes.shape == (motion.n_frames, 32)
    bones = {b for b, _ in target.bones}
    assert {"pelvis", "chest", *[f"{leg}_upper" for leg in QUADRUPED_LEGS]} <= bones
    err = R.direction_error_degrees(prior, codes, target.bones, target.directions)
    assert err.mean() < 12.0, err.mean()  # measured: Husky walk 4.3, Wolf gallop 7.8, Fox walk 7.6
    # the animal walks: its legs swing back and forth through the clip
    swing = np.ptp(target.directions[:, [b for b, _ in target.bones].index("back_left_upper"), 2])
    assert swing > 0.2


def test_a_rig_plays_another_rigs_clip_by_joint_names(realdata):
    """Husky posed by the Wolf's clip: the Wolf's local rotations, the Husky's own bone lengths."""
    from zpt_lib.io import read_gltf

    husky, wolf = read_gltf(realdata / "quaternius" / "Husky.glb"), read_gltf(realdata / "quaternius" / "Wolf.glb")
    clip, t = "AnimalArmature|Gallop", 0.3

    def local(rig, world, name):
        n = rig.node_names.index(name)
        p = rig.node_parents[n]
        return np.linalg.inv(world[p]) @ world[n]

    own, crossed, theirs = husky.node_world_matrices(clip, t), husky.node_world_matrices(clip, t, wolf), \
        wolf.node_world_matrices(clip, t)
    for name in ("Torso", "Neck1", "FrontUpperLeg.L", "BackUpperLeg.R"):
        assert np.allclose(local(husky, crossed, name)[:3, :3], local(wolf, theirs, name)[:3, :3], atol=1e-5)
        rest = local(husky, husky.node_world_matrices(), name)[:3, 3]
        assert np.allclose(local(husky, crossed, name)[:3, 3], rest, atol=1e-5)  # the Husky's bone
    assert not np.allclose(own, crossed, atol=1e-3)  # the two animals' gallops differ
    posed = husky.posed_vertices(clip, t, wolf)
    assert posed.shape == husky.local_positions.shape and np.isfinite(posed).all()
