"""The evaluation metrics (design section 5), on meshes already in the normalised frame of their
GT rest mesh (height 1, bounding box centred).

* PMD, the point-wise mesh distance of SPT/ZPT: the mean Euclidean distance between predicted and
  GT posed vertices, x100 (centimetres on a 1 m character). Other papers' "PMD"s differ (Neural
  Pose Transfer: mean squared error x1e-4; NBS: mean squared error in metres); ours is this one.
* ELS, the edge-length score: the mean over the mesh's edges of ``1 - | l_pred / l_gt - 1 |``.
  Doing nothing scores a high ELS, so ELS only means something next to PMD.
"""

from __future__ import annotations

import numpy as np


def pmd(predicted, target) -> float:
    """PMD x100 of (..., N, 3) vertex arrays (averaged over every leading axis too)."""
    return float(100 * np.linalg.norm(np.asarray(predicted) - np.asarray(target), axis=-1).mean())


def mesh_edges(faces) -> np.ndarray:
    """The unique undirected edges (E, 2) of a triangle mesh."""
    faces = np.asarray(faces, np.int64)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(edges, axis=1), axis=0)


def els(predicted, target, faces) -> float:
    """ELS of (..., N, 3) predicted and GT posed vertices sharing ``faces``."""
    e = mesh_edges(faces)
    lp = np.linalg.norm(np.asarray(predicted)[..., e[:, 0], :] - np.asarray(predicted)[..., e[:, 1], :], axis=-1)
    lt = np.linalg.norm(np.asarray(target)[..., e[:, 0], :] - np.asarray(target)[..., e[:, 1], :], axis=-1)
    keep = lt > 1e-12  # degenerate GT edges carry no length to compare
    return float((1 - np.abs(lp[keep] / lt[keep] - 1)).mean())
