"""The Character contract (design section 3) and mesh validation.

A :class:`Character` is a triangle mesh in the normalised frame (y up, centred on x and z, feet
at y = 0, height 1) that remembers the similarity back to its file's frame. Its vertex order is
the file's vertex order: nothing here merges or reorders vertices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from zpt_lib.errors import ZptError
from zpt_lib.geometry import Similarity


class MeshError(ZptError):
    """A mesh (or a file holding one) that cannot be used, with the file and the problem named."""


def validate_mesh(vertices, faces, source: str = "mesh") -> tuple[np.ndarray, np.ndarray]:
    """Check a mesh and return it as ``(float32 (N,3), int64 (F,3))``; raise :class:`MeshError`."""
    vertices = np.asarray(vertices)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise MeshError(f"{source}: expected vertices of shape (N, 3), got {vertices.shape}")
    if faces.size == 0:
        raise MeshError(f"{source}: the mesh has no faces (a point cloud cannot be posed)")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(f"{source}: expected triangle faces of shape (F, 3), got {faces.shape}")
    if not np.all(np.isfinite(vertices)):
        bad = int((~np.isfinite(vertices)).any(axis=1).sum())
        raise MeshError(f"{source}: {bad} vertices have NaN or infinite coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{source}: face indices must lie in [0, {len(vertices) - 1}], "
                        f"found {faces.min()}..{faces.max()}")
    return vertices.astype(np.float32), faces.astype(np.int64)


@dataclass
class Character:
    """A mesh in the normalised frame, with optional ground truth for evaluation.

    ``parts``, ``skin_weights``, ``joints``, ``joint_names`` and ``joint_parents`` are the GT rig
    (evaluation only: the method itself never reads them).
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "character"
    transform: Similarity = field(default_factory=Similarity)
    parts: Optional[np.ndarray] = None
    skin_weights: Optional[np.ndarray] = None
    joints: Optional[np.ndarray] = None
    joint_names: Optional[list] = None
    joint_parents: Optional[np.ndarray] = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.vertices, self.faces = validate_mesh(self.vertices, self.faces, self.name)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    def vertices_in_file_frame(self, vertices: Optional[np.ndarray] = None) -> np.ndarray:
        """``vertices`` (default: the rest mesh) mapped back to the file's frame and units."""
        return self.transform.to_file(self.vertices if vertices is None else vertices)

    def to_trimesh(self, vertices: Optional[np.ndarray] = None):
        import trimesh

        return trimesh.Trimesh(self.vertices if vertices is None else vertices, self.faces,
                               process=False)

    def __repr__(self) -> str:
        extras = [k for k in ("parts", "skin_weights", "joints") if getattr(self, k) is not None]
        return (f"Character({self.name!r}, {self.n_vertices} vertices, {len(self.faces)} faces"
                + (f", with {', '.join(extras)}" if extras else "") + ")")
