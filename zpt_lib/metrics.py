"""The evaluation metrics (design section 5), on meshes already in the normalised frame of their
GT rest mesh (height 1, bounding box centred).

* PMD, the point-wise mesh distance of SPT/ZPT, over the N vertices:
  ``PMD = 100 / N * sum_i || v_i - v*_i ||`` (predicted ``v``, GT posed ``v*``): centimetres on a
  1 m character. Other papers' "PMD"s differ (Neural Pose Transfer: mean squared error x1e-4; NBS:
  mean squared error in metres); ours is this one.
* ELS, the edge-length score, over the E unique edges ``(a, b)`` of the mesh:
  ``ELS = 1 / E * sum_(a,b) (1 - | l_ab / l*_ab - 1 |)`` with ``l_ab = ||v_a - v_b||``. 1 when every
  edge keeps its GT length; doing nothing also scores high, so ELS only means something next to PMD.
* Part accuracy: ``100 / N * #{i : predicted part_i = GT part_i}``, the GT part being the argmax of
  the GT skin weights merged into the K parts (:func:`zpt_lib.parts.parts_from_weights`).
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


def part_accuracy(predicted, target) -> float:
    """Part accuracy in %: the share of vertices whose predicted part is the GT part."""
    predicted, target = np.asarray(predicted), np.asarray(target)
    if predicted.shape != target.shape:
        raise ValueError(f"part labels of shape {predicted.shape} against GT of shape {target.shape}")
    return float(100 * (predicted == target).mean())


def vertex_distances(predicted, target) -> np.ndarray:
    """The PMD summand per vertex, x100: ``100 ||v_i - v*_i||`` (N,) for one pose. Its mean is PMD."""
    return 100 * np.linalg.norm(np.asarray(predicted) - np.asarray(target), axis=-1)


def vertex_edge_scores(predicted, target, faces) -> np.ndarray:
    """The ELS summand averaged over the edges around each vertex (N,), for one pose: where on
    the mesh edges stretch or shrink (1: every edge around the vertex keeps its GT length)."""
    e = mesh_edges(faces)
    predicted, target = np.asarray(predicted), np.asarray(target)
    lp = np.linalg.norm(predicted[e[:, 0]] - predicted[e[:, 1]], axis=-1)
    lt = np.linalg.norm(target[e[:, 0]] - target[e[:, 1]], axis=-1)
    scores = np.where(lt > 1e-12, 1 - np.abs(lp / np.maximum(lt, 1e-12) - 1), 1.0)
    total, count = np.zeros(len(target)), np.zeros(len(target))
    for end in (0, 1):
        np.add.at(total, e[:, end], scores)
        np.add.at(count, e[:, end], 1)
    return total / np.maximum(count, 1)


# ---------------------------------------------------------------------------------------------
# Intervals: how sure a mean over a few characters is
# ---------------------------------------------------------------------------------------------

#: Bootstrap resamples behind every interval the project reports.
BOOTSTRAP_RESAMPLES = 2000


def bootstrap_interval(values, level: float = 0.95, seed: int = 0, weights=None) -> tuple[float, float]:
    """A percentile bootstrap interval of the mean of ``values`` (one per character, say): resample
    them with replacement, take each resample's mean (weighted by ``weights`` when given: a
    character's pair count, so the interval is that of the pair-weighted mean a table prints),
    keep the middle ``level`` of those means. Seeded, so a report run twice prints the same interval."""
    values = np.asarray(values, np.float64)
    if len(values) < 2:
        return (float(values.mean()),) * 2 if len(values) else (float("nan"),) * 2
    w = np.ones_like(values) if weights is None else np.asarray(weights, np.float64)
    pick = np.random.default_rng(seed).integers(len(values), size=(BOOTSTRAP_RESAMPLES, len(values)))
    means = (values[pick] * w[pick]).sum(1) / w[pick].sum(1)
    low, high = np.percentile(means, [50 * (1 - level), 50 * (1 + level)])
    return float(low), float(high)


def paired_difference(a, b, level: float = 0.95, seed: int = 0) -> dict:
    """``a - b`` over the same items (characters, pairs): its mean and the bootstrap interval of
    that mean. Pairing removes what the items share (an easy character is easy for both methods),
    so a small real difference shows where two unpaired intervals would overlap."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    low, high = bootstrap_interval(d, level, seed)
    return {"mean": float(d.mean()), "interval": [low, high], "level": level}
