"""Stylized quadrupeds (the paper's stylized animals, Fig. 8): cartoon proportions plus accessories.

A stylized quadruped is a procedural animal (``data_gen.quadrupeds``) whose proportions are pushed
beyond the species' (big head, short or long legs, stout trunk, long or stubby tail), wearing
accessories chosen by its recipe. Horns, antlers, long ears, manes and wings grow out of the body
(extra capsules in the same smooth union, skinned to the bone they sit on); hats and saddles are
separate closed surfaces resting on it, skinned rigidly. Each accessory belongs to the part it sits
on, as the paper's antlers and hats belong to the head.

Two disjoint pools, as for humanoids: ``train`` (cats, dogs, horses and blends; rest pose only,
the unlabelled pool of the shape module) and ``test`` (hippos, the Table 3 role), with accessory
kinds that never occur in training (:data:`TEST_ONLY_KINDS`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from data_gen import quadrupeds as Q
from zpt_lib.character import Character

TRAIN_KINDS = ["horns", "long_ears", "mane", "wings", "hat", "saddle"]
TEST_ONLY_KINDS = ["antlers"]

#: Seed ranges of the stylized quadruped pools (disjoint from every other pool). Validation animals
#: are stylized hippos with the training pool's accessory kinds, from seeds of their own: the pool
#: that settings shared with the animals are chosen on.
STYLIZED_QUADRUPED_SEEDS = {"train": 80_000, "validation": 85_000, "test": 90_000}

_J = {n: i for i, n in enumerate(Q.QUADRUPED_JOINT_NAMES)}


@dataclass
class QuadrupedRecipe:
    seed: int
    pool: str
    params: Q.QuadrupedParams
    accessories: list  # of kinds

    def to_dict(self) -> dict:
        return {"seed": self.seed, "pool": self.pool, "params": self.params.to_dict(), "accessories": self.accessories}


def sample_quadruped_recipe(seed: int, pool: str) -> QuadrupedRecipe:
    """Cartoon proportions and 1-3 accessories (horns and antlers never together)."""
    if pool not in STYLIZED_QUADRUPED_SEEDS:
        raise ValueError(f"pool must be one of {', '.join(STYLIZED_QUADRUPED_SEEDS)}, got {pool!r}")
    rng = np.random.default_rng([seed, 13])
    p = Q.sample_quadruped_params(seed, pool)
    p = replace(p, head_radius=p.head_radius * rng.uniform(1.1, 1.8), leg_length=p.leg_length * rng.uniform(0.6, 1.15),
                torso_radius=p.torso_radius * rng.uniform(0.9, 1.3), snout_length=p.snout_length * rng.uniform(0.5, 1.3),
                tail_length=p.tail_length * rng.uniform(0.4, 1.6))
    kinds = TRAIN_KINDS + (TEST_ONLY_KINDS if pool == "test" else [])
    chosen = list(rng.choice(kinds, int(rng.integers(1, 4)), replace=False))
    if pool == "test" and "antlers" not in chosen and rng.uniform() < 0.5:
        chosen[0] = "antlers"  # the zero-shot kind on half of the test animals
    if "antlers" in chosen and "horns" in chosen:
        chosen.remove("horns")
    return QuadrupedRecipe(seed, pool, p, [str(k) for k in chosen])


def quadruped_recipe_seeds(pool: str, count: int) -> list[int]:
    return [STYLIZED_QUADRUPED_SEEDS[pool] + i for i in range(count)]


def accessory_capsules(kind: str, p: Q.QuadrupedParams, joints: np.ndarray) -> list:
    """The capsules of an accessory that grows out of the body (none for hats and saddles)."""
    head, hr, caps = joints[_J["head"]], p.head_radius, []
    add = lambda a, b, ra, rb, bone: caps.append(Q.Capsule(np.asarray(a, float), np.asarray(b, float), ra, rb, _J[bone]))  # noqa: E731
    for side in (1, -1):
        base = head + [side * 0.45 * hr, 0.7 * hr, 0.1 * hr]
        if kind == "horns":  # two segments curving out, then up and forward
            mid = base + hr * np.array([side * 0.5, 0.5, -0.1])
            add(base, mid, 0.22 * hr, 0.15 * hr, "head")
            add(mid, mid + hr * np.array([side * 0.2, 0.5, 0.3]), 0.15 * hr, 0.03 * hr, "head")
        elif kind == "antlers":  # a beam of three segments with two tines
            b1 = base + hr * np.array([side * 0.4, 0.8, -0.2])
            b2 = b1 + hr * np.array([side * 0.4, 0.7, -0.1])
            b3 = b2 + hr * np.array([side * 0.2, 0.6, 0.2])
            for a, b in ((base, b1), (b1, b2), (b2, b3)):
                add(a, b, 0.1 * hr, 0.08 * hr, "head")
            for fork in (b1, b2):
                add(fork, fork + hr * np.array([0, 0.35, 0.45]), 0.07 * hr, 0.03 * hr, "head")
        elif kind == "long_ears":  # floppy ears that hang beside the head
            root = head + [side * 0.6 * hr, 0.4 * hr, -0.1 * hr]
            add(root, root + hr * np.array([side * 0.6, -0.9, -0.2]), 0.3 * hr, 0.2 * hr, "head")
        elif kind == "wings":  # a fan of thin feathers from the shoulders, out and up
            root = joints[_J["chest"]] + [side * 0.6 * p.torso_radius, 0.8 * p.torso_radius, -0.2 * p.torso_radius]
            span = 1.6 * p.body_length
            for i, angle in enumerate(np.radians([10, 25, 40, 55])):  # thick enough for the marching-cubes grid
                tip = root + span * (0.9 - 0.15 * i) * np.array([side * np.cos(angle), np.sin(angle), -0.25])
                add(root, tip, 0.2 * p.torso_radius, 0.1 * p.torso_radius, "chest")
    if kind == "mane":  # tufts along the top of the neck
        chest = joints[_J["chest"]]
        for t in np.linspace(0.0, 1.0, 6):
            at = chest + t * (head - chest) + [0, 0.55 * p.torso_radius * (1 - t) + 0.5 * hr * t, 0]
            bone = "chest" if t < 0.2 else "neck" if t < 0.85 else "head"
            add(at, at + [0, 0.25 * p.torso_radius, -0.1 * p.torso_radius], 0.25 * p.torso_radius,
                0.1 * p.torso_radius, bone)
    return caps


def accessory_pieces(kind: str, p: Q.QuadrupedParams, joints: np.ndarray, body_vertices: np.ndarray) -> list:
    """The separate surfaces of an accessory that rests on the body: ``[(vertices, faces, bone)]``."""
    import trimesh

    if kind == "hat":  # a top hat on the crown of the head, with a brim
        head = joints[_J["head"]]
        top = body_vertices[np.linalg.norm(body_vertices[:, [0, 2]] - head[[0, 2]], axis=1) < 0.5 * p.head_radius][:, 1]
        y = (top.max() if len(top) else head[1] + p.head_radius) + 0.005
        hr = p.head_radius
        upright = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])  # trimesh's cylinders lie along z
        crown = trimesh.creation.cylinder(radius=0.55 * hr, height=0.9 * hr, transform=upright)
        crown.apply_translation([head[0], y + 0.5 * 0.9 * hr + 0.05 * hr, head[2]])
        brim = trimesh.creation.cylinder(radius=0.9 * hr, height=0.1 * hr, transform=upright)
        brim.apply_translation([head[0], y + 0.05 * hr, head[2]])
        return [(np.asarray(m.vertices), np.asarray(m.faces), "head") for m in (crown, brim)]
    if kind == "saddle":  # a curved blanket and seat on the middle of the back
        spine, r = joints[_J["spine"]], p.torso_radius
        seat = trimesh.creation.box(extents=[1.6 * r, 0.25 * r, 0.8 * p.body_length * 0.5])
        top = body_vertices[np.abs(body_vertices[:, 2] - spine[2]) < 0.2 * r][:, 1]
        seat.apply_translation([0, (top.max() if len(top) else spine[1] + r) + 0.13 * r, spine[2]])
        return [(np.asarray(seat.vertices), np.asarray(seat.faces), "spine")]
    return []


def make_stylized_quadruped(recipe: QuadrupedRecipe, name: str | None = None, resolution: int = 96) -> Character:
    """Build the stylized quadruped of ``recipe`` with its GT rig (see the module docstring)."""
    p = recipe.params
    joints = Q.rest_joints(p)
    caps = Q.capsules(p, joints) + [c for kind in recipe.accessories for c in accessory_capsules(kind, p, joints)]
    vertices, faces, weights = Q.mesh_capsules(caps, Q.blend_width(p), resolution)
    sizes = [len(vertices)]
    for kind in recipe.accessories:
        for v, f, bone in accessory_pieces(kind, p, joints, vertices):
            w = np.zeros((len(v), len(Q.QUADRUPED_JOINT_NAMES)), np.float32)
            w[:, _J[bone]] = 1
            faces = np.concatenate([faces, f + len(vertices)])
            vertices, weights = np.concatenate([vertices, v]), np.concatenate([weights, w])
            sizes.append(len(v))
    return Q.rigged_character(vertices, faces, weights, joints, name or f"stylized_quadruped_{recipe.pool}_{recipe.seed}",
                              {"kind": "stylized_quadruped", "recipe": recipe.to_dict(),
                               "accessories": list(recipe.accessories), "component_sizes": sizes})
