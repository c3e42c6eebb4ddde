"""Skeletons, forward kinematics and linear blend skinning in torch (batched, differentiable).

Convention (SMPL-like): at rest every joint's frame is aligned with the world axes, so a pose is
one *local* rotation per joint, relative to its parent, plus a root translation. Joint ``j``'s
world transform is ``G_j = G_parent(j) @ [R_j | rest_j - rest_parent(j)]``, and a vertex moves
by ``sum_j w_j * G_j @ [I | -rest_j] @ v`` (linear blend skinning).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


@dataclass
class Skeleton:
    """Joint names, parent indices (-1 for the root) and rest positions (J, 3)."""

    names: list
    parents: np.ndarray
    rest_joints: np.ndarray

    def __post_init__(self):
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.rest_joints = np.asarray(self.rest_joints, dtype=np.float32)
        if len(self.names) != len(self.parents) or len(self.parents) != len(self.rest_joints):
            raise ValueError("skeleton names, parents and rest joints differ in length")
        if any(p >= i for i, p in enumerate(self.parents)):
            raise ValueError("skeleton joints must be ordered parents-first")

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)


def _batched(x, dims: int):
    """Add a leading batch axis when ``x`` has ``dims`` dimensions; report whether it did."""
    return (x.unsqueeze(0), True) if x.dim() == dims else (x, False)


def forward_kinematics(rotations, rest_joints, parents, translation=None):
    """World transforms of every joint.

    rotations: (B, J, 3, 3) local rotations; rest_joints: (J, 3) or (B, J, 3);
    parents: sequence of J ints (parents first); translation: (B, 3) root offset or None.
    Returns ``(posed_joints (B, J, 3), skinning_transforms (B, J, 4, 4))`` where the skinning
    transform of joint j maps a rest-pose point to its posed position if rigidly bound to j.

    The chain is walked a generation at a time (all joints of one depth in one product): the
    same arithmetic as joint by joint, in a tenth of the operations for a 31-joint body, which
    is what a short fit over poses (a few hundred tiny steps) spends its time on.
    """
    import torch

    rotations = torch.as_tensor(rotations)
    batch = rotations.shape[0]
    rest = torch.as_tensor(rest_joints, dtype=rotations.dtype, device=rotations.device)
    if rest.dim() == 2:
        rest = rest.expand(batch, -1, -1)
    generations, order = _generations(tuple(int(p) for p in parents))
    roots = generations[0][0]
    world_rot = [rotations[:, roots]]
    world_pos = [rest[:, roots] if translation is None else
                 rest[:, roots] + torch.as_tensor(translation, dtype=rotations.dtype)[:, None]]
    for joints, parent_slots, parent_joints in generations[1:]:
        parent_rot, parent_pos = world_rot[-1][:, parent_slots], world_pos[-1][:, parent_slots]
        bone = (rest[:, joints] - rest[:, parent_joints]).unsqueeze(-1)
        world_rot.append(parent_rot @ rotations[:, joints])
        world_pos.append(parent_pos + (parent_rot @ bone).squeeze(-1))
    rot = torch.cat(world_rot, dim=1)[:, order]
    pos = torch.cat(world_pos, dim=1)[:, order]
    # skinning transform: x -> rot @ (x - rest_j) + pos_j
    shift = pos - (rot @ rest.unsqueeze(-1)).squeeze(-1)
    transforms = torch.zeros(batch, len(parents), 4, 4, dtype=rot.dtype, device=rot.device)
    transforms[..., :3, :3] = rot
    transforms[..., :3, 3] = shift
    transforms[..., 3, 3] = 1
    return pos, transforms


@functools.lru_cache(maxsize=64)
def _generations(parents: tuple):
    """The joints by depth: per generation ``(joints, where each one's parent sits in the
    previous generation, the parents)`` as index lists, and the order that puts the
    generations' concatenation back in joint order."""
    depth = []
    for j, p in enumerate(parents):
        if p >= j:
            raise ValueError(f"joint {j}'s parent {p} does not come before it: parents must come first")
        depth.append(0 if p < 0 else depth[p] + 1)
    generations, slot = [], {}
    for d in range(max(depth) + 1):
        joints = [j for j in range(len(parents)) if depth[j] == d]
        previous = generations[-1][0] if generations else []
        generations.append((joints, [previous.index(parents[j]) for j in joints] if d else [],
                            [parents[j] for j in joints] if d else []))
        slot.update({j: len(slot) + i for i, j in enumerate(joints)})
    order = [slot[j] for j in range(len(parents))]
    return generations, order


def skin(vertices, weights, transforms):
    """Linear blend skinning: vertices (N,3)|(B,N,3), weights (N,J), transforms (B,J,4,4)."""
    import torch

    transforms = torch.as_tensor(transforms)
    weights = torch.as_tensor(weights, dtype=transforms.dtype, device=transforms.device)
    verts = torch.as_tensor(vertices, dtype=transforms.dtype, device=transforms.device)
    if verts.dim() == 2:
        verts = verts.expand(transforms.shape[0], -1, -1)
    blended = torch.einsum("nj,bjrc->bnrc", weights, transforms[..., :3, :])  # (B, N, 3, 4)
    return (blended[..., :3] @ verts.unsqueeze(-1)).squeeze(-1) + blended[..., 3]


def lbs(vertices, weights, rotations, rest_joints, parents, translation=None):
    """Pose a mesh: returns ``(posed_vertices (B, N, 3), posed_joints (B, J, 3))``.

    Accepts a single pose (J, 3, 3) as well as a batch (B, J, 3, 3); the output then has B = 1.
    """
    import torch

    rotations, _ = _batched(torch.as_tensor(rotations), 3)
    joints, transforms = forward_kinematics(rotations, rest_joints, parents, translation)
    return skin(vertices, weights, transforms), joints


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) that turns direction ``a`` into direction ``b``."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-9:
        if c > 0:
            return np.eye(3)
        # opposite directions: turn half a circle about any axis orthogonal to a
        ortho = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        ortho /= np.linalg.norm(ortho)
        return 2 * np.outer(ortho, ortho) - np.eye(3)
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def pose_character(character, rotations, translation=None):
    """Pose a character that carries a rig (``skin_weights``, ``joints``, ``joint_parents``).

    rotations: (J, 3, 3) or (B, J, 3, 3) local rotations; translation: (3,) or (B, 3).
    Returns posed vertices as a float32 numpy array, (N, 3) for one pose, (B, N, 3) for a batch.
    """
    import torch

    if character.skin_weights is None or character.joints is None:
        raise ValueError(f"{character.name}: posing needs a rig (skin weights and joints)")
    rotations = torch.as_tensor(rotations, dtype=torch.float64)
    single = rotations.dim() == 3
    rotations = rotations[None] if single else rotations
    if translation is not None:
        translation = torch.as_tensor(translation, dtype=torch.float64).reshape(-1, 3)
    verts, _ = lbs(character.vertices.astype(np.float64), character.skin_weights.astype(np.float64),
                   rotations, character.joints.astype(np.float64), character.joint_parents,
                   translation)
    verts = verts.numpy().astype(np.float32)
    return verts[0] if single else verts
