"""Human bodies from Anny (the paper's SMPL role), in a T-pose rest pose, normalised.

Anny (``anny.Anny(rig="cmu_mb")``) gives a rest mesh in an A-pose, Z-up, in metres, with 31 CMU
bones and their skin weights. We turn it into our frame (y up, facing +z, left at +x), lift the
arms to horizontal with our own LBS (the paper's characters rest in a T-pose), and normalise
(height 1, feet at y = 0). The merged K-part label of every vertex comes from the skin weights.

Anny must be imported before any pyvista plotter exists (REFERENCE.md: a real segfault).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from zpt_lib.character import Character
from zpt_lib.geometry import UP_AXIS_ROTATIONS, normalise
from zpt_lib.parts import parts_from_weights
from zpt_lib.skeleton import Skeleton, forward_kinematics, lbs, rotation_between

#: Phenotype ranges we sample (Anny's own scale is 0..1 for each). Age stays adult.
PHENOTYPE_RANGES = {
    "gender": (0.0, 1.0),
    "age": (0.5, 0.9),
    "muscle": (0.0, 1.0),
    "weight": (0.0, 1.0),
    "height": (0.1, 0.9),
    "proportions": (0.1, 0.9),
}

#: A few of Anny's local changes, each sampled in the given range (limb lengths, belly, head...).
LOCAL_CHANGE_RANGES = {
    "measure-upperarm-length-incr": (-0.5, 0.5),
    "measure-lowerarm-length-incr": (-0.5, 0.5),
    "upperlegs-height-incr": (-0.5, 0.5),
    "lowerlegs-height-incr": (-0.5, 0.5),
    "stomach-pregnant-incr": (-0.3, 0.6),
    "head-scale-vert-incr": (-0.3, 0.5),
    "torso-scale-horiz-incr": (-0.4, 0.4),
    "hip-scale-horiz-incr": (-0.4, 0.4),
}

#: The joint chains lifted to horizontal for the T-pose, and the child that sets each direction.
T_POSE_CHAINS = {
    +1.0: [("LeftArm", "LeftForeArm"), ("LeftForeArm", "LeftHand"), ("LeftHand", "LeftHandFinger1")],
    -1.0: [("RightArm", "RightForeArm"), ("RightForeArm", "RightHand"),
           ("RightHand", "RightHandFinger1")],
}

_MODEL = None


def anny_model():
    """The one Anny model of the project (built once, cached in ``.cache/anny``)."""
    global _MODEL
    if _MODEL is None:
        from zpt_lib.config import cache_dir

        os.environ.setdefault("ANNY_CACHE_DIR", str(cache_dir("anny")))
        try:
            import warp

            # no start-up banner or kernel-load timings in outputs (the notebooks compare them)
            warp.config.quiet = True
            if hasattr(warp, "LOG_WARNING"):
                warp.config.log_level = warp.LOG_WARNING
        except ImportError:
            pass
        try:
            import anny
        except ImportError as err:  # pragma: no cover - depends on the environment
            raise ImportError("data_gen needs the Anny body model: pip install anny") from err
        import torch

        with torch.no_grad():
            _MODEL = anny.Anny(rig="cmu_mb", local_changes=list(LOCAL_CHANGE_RANGES))
    return _MODEL


@dataclass
class BodyParams:
    """What makes one body: Anny phenotypes and local changes, with the seed that drew them."""

    seed: int
    phenotypes: dict
    local_changes: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"seed": self.seed, "phenotypes": self.phenotypes, "local_changes": self.local_changes}


def sample_body_params(seed: int, local_change_share: float = 0.5) -> BodyParams:
    """Draw phenotypes in :data:`PHENOTYPE_RANGES` and, for about half of the local
    changes, a value in :data:`LOCAL_CHANGE_RANGES`; all from ``seed``."""
    rng = np.random.default_rng(seed)
    phenotypes = {k: round(float(rng.uniform(*r)), 4) for k, r in PHENOTYPE_RANGES.items()}
    # most people are clearly female or male: draw gender from a U-shaped Beta(0.5, 0.5)
    phenotypes["gender"] = round(float(rng.beta(0.5, 0.5)), 4)
    local = {k: round(float(rng.uniform(*r)), 4) for k, r in LOCAL_CHANGE_RANGES.items()
             if rng.random() < local_change_share}
    return BodyParams(seed, phenotypes, local)


def _anny_rest(params: BodyParams):
    """Anny's A-pose rest mesh for ``params``, in Anny's frame (Z-up, metres)."""
    import torch

    model = anny_model()
    with torch.no_grad():
        out = model(phenotype_kwargs={k: torch.tensor([v]) for k, v in params.phenotypes.items()},
                    local_changes_kwargs={k: torch.tensor([v]) for k, v in params.local_changes.items()})
    return out["rest_vertices"][0].double().numpy(), out["rest_bone_heads"][0].double().numpy()


def anny_skin_weights(n_vertices: int) -> np.ndarray:
    """Anny's sparse skinning (up to 7 bones per vertex) as a dense (N, 31) float32 matrix."""
    model = anny_model()
    idx = model.vertex_bone_indices.numpy()
    w = model.vertex_bone_weights.double().numpy()
    dense = np.zeros((n_vertices, len(model.bone_labels)))
    np.add.at(dense, (np.repeat(np.arange(n_vertices), idx.shape[1]), idx.ravel()), w.ravel())
    return (dense / dense.sum(axis=1, keepdims=True)).astype(np.float32)


def t_pose_rotations(skeleton: Skeleton) -> np.ndarray:
    """Local rotations (J, 3, 3) that lift both arms of an A-posed skeleton to horizontal (+-x)."""
    import torch

    rotations = np.tile(np.eye(3), (skeleton.n_joints, 1, 1))
    for side, chain in T_POSE_CHAINS.items():
        for joint, child in chain:
            j, c = skeleton.index(joint), skeleton.index(child)
            rot = torch.tensor(rotations)[None]
            posed, transforms = forward_kinematics(rot, skeleton.rest_joints.astype(np.float64),
                                                   skeleton.parents)
            posed, world = posed[0].numpy(), transforms[0, :, :3, :3].numpy()
            align = rotation_between(posed[c] - posed[j], np.array([side, 0.0, 0.0]))
            parent_world = world[skeleton.parents[j]]
            rotations[j] = parent_world.T @ align @ world[j]
    return rotations


def make_body(params: BodyParams, name: str = "body") -> Character:
    """Build one T-posed, normalised body with its GT rig (parts, skin weights, joints)."""
    model = anny_model()
    vertices, joints = _anny_rest(params)
    to_y_up = UP_AXIS_ROTATIONS["z"]
    vertices, joints = vertices @ to_y_up.T, joints @ to_y_up.T
    names = list(model.bone_labels)
    skeleton = Skeleton(names, np.asarray(model.bone_parents), joints)
    weights = anny_skin_weights(len(vertices))
    rotations = t_pose_rotations(skeleton)
    posed, posed_joints = lbs(vertices, weights.astype(np.float64), rotations, joints, skeleton.parents)
    posed, posed_joints = posed[0].numpy(), posed_joints[0].numpy()
    normalised, transform = normalise(posed)
    return Character(
        vertices=normalised,
        faces=model.get_triangular_faces().numpy() if hasattr(model, "get_triangular_faces")
        else model.faces.numpy(),
        name=name,
        transform=transform,
        parts=parts_from_weights(weights, names),
        skin_weights=weights,
        joints=transform.to_normalised(posed_joints),
        joint_names=names,
        joint_parents=skeleton.parents,
        meta={"kind": "anny_body", **params.to_dict()},
    )
