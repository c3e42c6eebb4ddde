import numpy as np
import torch

from zpt_lib.skeleton import (
    Skeleton,
    forward_kinematics,
    lbs,
    pose_character,
    rotation_between,
)


def test_lbs_at_rest_is_identity(bodies):
    for body in bodies:
        eye = np.tile(np.eye(3), (2, len(body.joint_names), 1, 1))
        posed = pose_character(body, eye)
        assert posed.shape == (2, body.n_vertices, 3)
        assert np.abs(posed - body.vertices).max() < 1e-5


def test_forward_kinematics_chain():
    rest = torch.tensor([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]], dtype=torch.float64)
    rot = torch.eye(3, dtype=torch.float64).repeat(1, 3, 1, 1)
    rot[0, 1] = torch.tensor(rotation_between(np.array([1, 0, 0.0]), np.array([0, 1, 0.0])))
    joints, _ = forward_kinematics(rot, rest, [-1, 0, 1])
    assert torch.allclose(joints[0, 2], torch.tensor([1, 1, 0.0], dtype=torch.float64))


def test_lbs_is_differentiable():
    rest = torch.tensor([[0, 0, 0], [0, 1, 0.0]])
    verts = torch.tensor([[0, 0.5, 0], [0.1, 1.5, 0.0]])
    weights = torch.tensor([[1, 0], [0.2, 0.8]])
    angle = torch.tensor(0.3, requires_grad=True)
    c, s = torch.cos(angle), torch.sin(angle)
    r1 = torch.stack([torch.stack([c, -s, 0 * c]), torch.stack([s, c, 0 * c]),
                      torch.tensor([0, 0, 1.0])])
    rot = torch.stack([torch.eye(3), r1])[None]
    posed, _ = lbs(verts, weights, rot, rest, [-1, 0])
    posed.sum().backward()
    assert angle.grad is not None and angle.grad.abs() > 0


def test_skeleton_rejects_bad_order():
    import pytest

    with pytest.raises(ValueError, match="parents-first"):
        Skeleton(["a", "b"], [1, -1], np.zeros((2, 3)))


def _joint_by_joint(rotations, rest, parents, translation):
    """World rotations and positions composed one joint at a time, parents first."""
    world_rot, world_pos = [], []
    for j, p in enumerate(parents):
        if p < 0:
            world_rot.append(rotations[:, j])
            world_pos.append(rest[j] + translation)
        else:
            world_rot.append(world_rot[p] @ rotations[:, j])
            world_pos.append(world_pos[p] + (world_rot[p] @ (rest[j] - rest[p])[:, None])[..., 0])
    return torch.stack(world_rot, 1), torch.stack(world_pos, 1)


def test_forward_kinematics_by_generation_composes_like_joint_by_joint():
    """A branching tree with two roots and uneven depths: the generation-at-a-time walk gives the
    very transforms of composing joint by joint."""
    parents = [-1, 0, 1, 1, 0, 4, 5, 6, -1, 8, 3]
    gen = torch.Generator().manual_seed(0)
    skew = torch.randn(4, len(parents), 3, 3, generator=gen, dtype=torch.float64)
    rotations = torch.linalg.matrix_exp(skew - skew.transpose(-1, -2))
    rest = torch.randn(len(parents), 3, generator=gen, dtype=torch.float64)
    translation = torch.randn(4, 3, generator=gen, dtype=torch.float64)
    joints, transforms = forward_kinematics(rotations, rest, parents, translation)
    want_rot, want_pos = _joint_by_joint(rotations, rest, parents, translation[:, None].squeeze(1))
    assert torch.allclose(transforms[..., :3, :3], want_rot, atol=1e-12)
    assert torch.allclose(joints, want_pos, atol=1e-12)
    shift = want_pos - (want_rot @ rest[None, :, :, None])[..., 0]
    assert torch.allclose(transforms[..., :3, 3], shift, atol=1e-12)


def test_forward_kinematics_rejects_a_child_before_its_parent():
    import pytest

    with pytest.raises(ValueError, match="parents must come first"):
        forward_kinematics(torch.eye(3).repeat(1, 2, 1, 1), torch.zeros(2, 3), [1, -1])
