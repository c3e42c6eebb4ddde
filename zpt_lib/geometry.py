"""Geometry: the normalised frame, occupancy by generalised winding numbers, point sampling.

Everything here is numpy in, numpy out (float32 positions, int64 faces).

The normalised frame (design section 3): y up, the bounding box centred on x and z, the
lowest point at y = 0, height 1. :class:`Similarity` keeps the transform back to the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# ---------------------------------------------------------------------------------------------
# The normalised frame
# ---------------------------------------------------------------------------------------------

#: Rotations that bring a file's up axis to +y (the rest of our code assumes y up).
UP_AXIS_ROTATIONS = {
    "y": np.eye(3),
    "z": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),  # (x, y, z) -> (x, z, -y)
}


@dataclass
class Similarity:
    """``normalised = scale * rotation @ (x - offset)``; :meth:`to_file` undoes it."""

    scale: float = 1.0
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def to_normalised(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        return (self.scale * (points - self.offset) @ self.rotation.T).astype(np.float32)

    def to_file(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        return (points / self.scale @ self.rotation + self.offset).astype(np.float32)

    def to_dict(self) -> dict:
        return {"scale": float(self.scale), "offset": np.asarray(self.offset).tolist(),
                "rotation": np.asarray(self.rotation).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Similarity":
        return cls(float(d["scale"]), np.asarray(d["offset"], float), np.asarray(d["rotation"], float))


def normalising_transform(vertices: np.ndarray, up: str = "y") -> Similarity:
    """The similarity that maps ``vertices`` (with the given up axis) into the normalised frame."""
    if up not in UP_AXIS_ROTATIONS:
        raise ValueError(f"up axis must be one of {sorted(UP_AXIS_ROTATIONS)}, got {up!r}")
    rotation = UP_AXIS_ROTATIONS[up]
    rotated = np.asarray(vertices, dtype=np.float64) @ rotation.T
    lo, hi = rotated.min(axis=0), rotated.max(axis=0)
    height = hi[1] - lo[1]
    if not np.isfinite(height) or height <= 0:
        raise ValueError("the mesh has zero height along its up axis, so it cannot be normalised")
    # offset in the file frame: the point that must land on (0, 0, 0)
    anchor = np.array([(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2])
    return Similarity(scale=1.0 / height, offset=anchor @ rotation, rotation=rotation)


@dataclass
class UpGuess:
    """The up axis read off a character's rest shape: the axis, the evidence, and whether it is weak."""

    axis: str  # "y" or "z"
    ratio: float  # the larger over the smaller candidate extent (1: no evidence either way)
    reason: str

    @property
    def weak(self) -> bool:
        return self.ratio < 1.25


def detect_up(vertices: np.ndarray, category: str = "human") -> UpGuess:
    """Whether a file is Y-up or Z-up, from its rest shape (both conventions keep x as left-right).

    A standing biped is taller than it is deep (even a chibi with a big head and a backpack), so
    its up is the longer of the file's y and z extents; a four-legged animal is longer than it is
    tall, so its up is the shorter one. The ratio of the two extents is the evidence: near 1 the
    guess is weak and the caller should say so (and the user pass ``--up``).
    """
    extent = np.ptp(np.asarray(vertices, dtype=np.float64), axis=0)
    y, z = float(extent[1]), float(extent[2])
    if category == "quadruped":
        axis = "y" if y <= z else "z"
        what = "an animal is longer than it is tall"
    else:
        axis = "y" if y >= z else "z"
        what = "a standing character is taller than it is deep"
    ratio = max(y, z) / max(min(y, z), 1e-12)
    return UpGuess(axis, ratio, f"{what}: y extent {y:.3g}, z extent {z:.3g}")


def normalise(vertices: np.ndarray, up: str = "y") -> tuple[np.ndarray, Similarity]:
    """Return ``vertices`` in the normalised frame and the :class:`Similarity` that did it."""
    transform = normalising_transform(vertices, up)
    return transform.to_normalised(vertices), transform


# ---------------------------------------------------------------------------------------------
# Occupancy: generalised winding numbers
# ---------------------------------------------------------------------------------------------

def _igl_arrays(vertices, faces, points):
    return (np.ascontiguousarray(vertices, dtype=np.float64),
            np.ascontiguousarray(faces, dtype=np.int64),
            np.ascontiguousarray(points, dtype=np.float64))


def winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
                    exact: bool = False) -> np.ndarray:
    """Generalised winding number of each point (1 inside a closed surface, 0 outside).

    ``exact=False`` uses libigl's fast hierarchical approximation (Barnes-Hut, Jacobson et al.
    2018); ``exact=True`` sums the solid angles of every triangle. Both are well defined on open,
    multi-component and self-intersecting meshes, which is why we use them for occupancy.
    """
    import igl

    v, f, q = _igl_arrays(vertices, faces, points)
    if len(q) == 0:
        return np.zeros(0)
    return igl.winding_number(v, f, q) if exact else igl.fast_winding_number(v, f, q)


def occupancy(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
              exact: bool = False) -> np.ndarray:
    """Boolean inside/outside per point: winding number above 1/2."""
    return winding_numbers(vertices, faces, points, exact=exact) > 0.5


# ---------------------------------------------------------------------------------------------
# Sampling
# ---------------------------------------------------------------------------------------------

def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = np.asarray(vertices, dtype=np.float64)[faces]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def sample_surface(vertices: np.ndarray, faces: np.ndarray, n: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area-uniform surface samples as ``(points, face_index, barycentric)``.

    The barycentric coordinates make the same material point on any deformation of the mesh:
    ``points_on_surface(posed_vertices, faces, face_index, barycentric)`` (design section 3).
    """
    areas = face_areas(vertices, faces)
    if areas.sum() <= 0:
        raise ValueError("the mesh has zero surface area, so no surface points can be sampled")
    face_index = rng.choice(len(faces), size=n, p=areas / areas.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    barycentric = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
    points = points_on_surface(vertices, faces, face_index, barycentric)
    return points, face_index, barycentric.astype(np.float32)


def points_on_surface(vertices, faces, face_index, barycentric):
    """Positions of barycentric samples; works for numpy arrays and for torch tensors (B, N, 3)."""
    corners = vertices[..., faces[face_index], :]  # (..., n, 3, 3)
    return (corners * barycentric[..., None]).sum(axis=-2) if isinstance(corners, np.ndarray) \
        else (corners * barycentric[..., None]).sum(dim=-2)


def sample_uniform(n: int, rng: np.random.Generator, lo=(-0.6, -0.05, -0.6), hi=(0.6, 1.05, 0.6)):
    """Uniform points in a box (default: the normalised frame's character box with a margin)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    return (lo + rng.random((n, 3)) * (hi - lo)).astype(np.float32)


def sample_near_surface(vertices, faces, n: int, rng: np.random.Generator,
                        sigmas=(0.005, 0.03)) -> np.ndarray:
    """Surface samples pushed off the surface by isotropic Gaussian noise, half per sigma."""
    points, _, _ = sample_surface(vertices, faces, n, rng)
    sigma = np.resize(np.asarray(sigmas, np.float64), n)
    return (points + rng.normal(size=(n, 3)) * sigma[:, None]).astype(np.float32)


def sample_occupancy(vertices, faces, n: int, rng: np.random.Generator,
                     uniform_share: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Occupancy training samples: ``(points (n,3) float32, inside (n,) bool)``.

    A share of points is uniform in the box around the character; the rest lie near the
    surface, where the decision boundary is (the usual DeepSDF / occupancy-network recipe).
    """
    n_uniform = int(round(n * uniform_share))
    lo = vertices.min(axis=0) - 0.05
    hi = vertices.max(axis=0) + 0.05
    points = np.concatenate([sample_uniform(n_uniform, rng, lo, hi),
                             sample_near_surface(vertices, faces, n - n_uniform, rng)])
    return points, occupancy(vertices, faces, points)


def weld(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6):
    """A welded copy: vertices closer than ``tol`` merged (flat-shading splits, glTF seams).

    Returns ``(welded_vertices, welded_faces, index)`` with ``welded_vertices[index]`` giving a
    position per original vertex, so results on the copy map back to the file's vertex order.
    """
    keys = np.round(np.asarray(vertices, np.float64) / tol).astype(np.int64)
    _, first, index = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    index = index.ravel()
    return np.asarray(vertices)[first].astype(np.float32), index[faces].astype(np.int64), index


def mesh_pieces(vertices, faces) -> np.ndarray:
    """(N,) the connected piece of each vertex, after welding vertices at the same position (a
    flat-shaded or UV-split mesh is one piece, not one per face)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    vertices = np.asarray(vertices, np.float64)
    size = float(np.ptp(vertices, axis=0).max()) or 1.0
    _, welded = np.unique(np.round(vertices / (1e-6 * size)).astype(np.int64), axis=0, return_inverse=True)
    welded = welded.ravel()
    f = welded[np.asarray(faces)]
    n = int(welded.max()) + 1
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels[welded]


def turn_about_y(angle: float) -> np.ndarray:
    """The rotation (3, 3) by ``angle`` radians about the vertical (+y) axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float64)
