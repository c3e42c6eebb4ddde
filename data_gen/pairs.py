"""Training pairs made on the fly (design section 3): no pair files on disk.

A pair is a body at rest and the same body in a target pose. Surface points are sampled once by
barycentric coordinates; the same coordinates on the posed mesh give each point's target, so the
offsets ``posed - rest`` are exact, whatever the pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_gen.poses import euler_to_rotmat
from zpt_lib.geometry import points_on_surface, sample_surface
from zpt_lib.skeleton import pose_character


@dataclass
class Pairs:
    """``rest`` and ``posed`` surface points (B, n, 3), the body index and pose (Euler) of each."""

    rest: np.ndarray
    posed: np.ndarray
    body_index: np.ndarray
    euler: np.ndarray

    @property
    def offsets(self) -> np.ndarray:
        return self.posed - self.rest


def sample_pairs(bodies, euler_pool: np.ndarray, n_pairs: int, n_points: int,
                 rng: np.random.Generator) -> Pairs:
    """Draw ``n_pairs`` (body, pose) pairs from ``bodies`` and ``euler_pool`` (P, J, 3 degrees)
    and ``n_points`` surface points on each; posing is batched per body."""
    body_index = rng.integers(len(bodies), size=n_pairs)
    euler = euler_pool[rng.integers(len(euler_pool), size=n_pairs)]
    rest = np.zeros((n_pairs, n_points, 3), np.float32)
    posed = np.zeros_like(rest)
    for b in np.unique(body_index):
        rows = np.flatnonzero(body_index == b)
        body = bodies[b]
        posed_meshes = pose_character(body, euler_to_rotmat(euler[rows]))
        for row, mesh in zip(rows, posed_meshes):
            rest[row], faces, bary = sample_surface(body.vertices, body.faces, n_points, rng)
            posed[row] = points_on_surface(mesh, body.faces, faces, bary)
    return Pairs(rest, posed, body_index, euler)
