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
