"""A rig-free baseline, run through the same evaluation as our method (design section 5).

**Skinning transfer** is what an artist without a rig would reach for: take a rigged human (the
source body), put the character's rest mesh beside it in the same frame (both normalised: height 1,
bounding box centred, the same up and facing axes), give every character vertex the skin weights of
its nearest point on the body's surface (interpolated inside that triangle), and pose the
character by linear blend skinning with the *body's* bones and the target pose's rotations.

It is exact for a body that matches the source body, and it fails the way stylized characters make
it fail: a big head's vertices near the shoulders take shoulder weights, a cape takes the arms',
joints sit where the human's are, not where the character's are (paper section 1).

    from zpt_lib.baselines import SkinningTransfer
    baseline = SkinningTransfer.from_subject(models.driving_body)
    posed = baseline.pose(character.vertices, rotations)       # (B, N, 3)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def nearest_surface_weights(points, vertices, faces, weights) -> np.ndarray:
    """Per-vertex attributes ``weights`` (V, J) of a mesh carried to ``points`` (N, 3): each point
    takes the barycentric blend at its closest point on the surface (libigl's AABB tree)."""
    import igl

    from zpt_lib.geometry import _igl_arrays

    v, f, p = _igl_arrays(vertices, faces, points)
    _, face, closest = igl.point_mesh_squared_distance(p, v, f)
    corners = f[np.asarray(face, np.int64)]
    bary = igl.barycentric_coordinates(closest, v[corners[:, 0]], v[corners[:, 1]], v[corners[:, 2]])
    bary = np.clip(bary, 0.0, 1.0)  # the closest point lies in its triangle; clip rounding
    bary /= bary.sum(1, keepdims=True)
    out = np.einsum("nk,nkj->nj", bary, np.asarray(weights, np.float64)[corners])
    return (out / out.sum(1, keepdims=True)).astype(np.float32)


@dataclass
class SkinningTransfer:
    """The source body's rig: its rest surface, skin weights over its joints, joints and parents."""

    vertices: np.ndarray
    faces: np.ndarray
    skin_weights: np.ndarray
    joints: np.ndarray
    parents: np.ndarray

    @classmethod
    def from_subject(cls, body) -> "SkinningTransfer":
        """From a rigged :class:`zpt_lib.ttt.Subject` (the shipped driving body)."""
        return cls(body.vertices, body.faces, body.skin_weights, body.rig_joints, np.asarray(body.rig_parents))

    def weights_for(self, character_vertices) -> np.ndarray:
        """The character's skin weights (N, J), copied from the body's nearest surface points."""
        return nearest_surface_weights(character_vertices, self.vertices, self.faces, self.skin_weights)

    def pose(self, character_vertices, rotations, weights=None) -> np.ndarray:
        """The character posed (B, N, 3) by LBS with the body's bones; ``rotations`` (B, J, 3, 3)
        local joint rotations of the body's skeleton (e.g. a pose code decoded by the prior)."""
        import torch

        from zpt_lib.skeleton import lbs

        weights = self.weights_for(character_vertices) if weights is None else weights
        rotations = torch.as_tensor(np.asarray(rotations, np.float64)).reshape(-1, len(self.joints), 3, 3)
        posed, _ = lbs(np.asarray(character_vertices, np.float64), weights.astype(np.float64), rotations,
                       np.asarray(self.joints, np.float64), self.parents)
        return posed.numpy().astype(np.float32)
