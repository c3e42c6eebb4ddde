"""Clothed humans (the paper's MGN role): Anny bodies with garment layers, in a test pool (read
by ``zpt eval`` only) and a validation pool (for choosing settings: ``benchmarks/ttt_sweep.py
--category clothed``). No clothed human trains anything.

Garments are offset surfaces of body regions (shirt, trousers, coat, hood) or a flared tube
(skirt), skinned from the body: a garment vertex takes the skin weights and part of the body
vertex it was offset from (or, for the skirt, of the nearest hip and thigh vertices). Two ways to
dress a body, both common in real assets:

* ``layered``: the garments are separate surfaces over the full body;
* ``merged``: the skin under each garment is removed, so the garment is the character's surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_gen import bodies as body_lib
from data_gen.poses import JOINT_NAMES
from data_gen.stylized import Anatomy, _cloth_accessory, _concat, pool_seeds
from zpt_lib.character import Character
from zpt_lib.geometry import normalise
from zpt_lib.parts import PART_NAMES

#: Parts each garment covers, and how far (in the normalised frame: 0.01 is about 1.7 cm) it
#: stands off the skin.
GARMENTS = {
    "shirt": (["abdomen", "spine", "chest", "left_shoulder", "right_shoulder", "left_upper_arm",
               "right_upper_arm"], 0.008),
    "long_shirt": (["abdomen", "spine", "chest", "left_shoulder", "right_shoulder", "left_upper_arm",
                    "right_upper_arm", "left_lower_arm", "right_lower_arm"], 0.008),
    "trousers": (["pelvis", "left_upper_leg", "right_upper_leg", "left_lower_leg", "right_lower_leg"], 0.008),
    "shorts": (["pelvis", "left_upper_leg", "right_upper_leg"], 0.008),
    "coat": (["abdomen", "spine", "chest", "left_shoulder", "right_shoulder", "left_upper_arm",
              "right_upper_arm", "left_lower_arm", "right_lower_arm", "pelvis", "neck"], 0.02),
    "hood": (["head", "neck"], 0.018),
}
OUTFITS = [["shirt", "trousers"], ["long_shirt", "shorts"], ["shirt", "skirt"], ["coat", "trousers"],
           ["coat", "hood", "trousers"], ["long_shirt", "skirt", "hood"]]

#: Seeds of the clothed pools (disjoint from every other pool): test from 50,000, validation from 55,000.
CLOTHED_SEED = 50_000
CLOTHED_POOL_SEEDS = {"validation": 55_000, "test": CLOTHED_SEED}
CLOTHED_POOL_SIZE = 5_000


def clothed_pool_seeds(pool: str, count: int) -> list:
    """The first ``count`` seeds of the clothed ``pool`` ("validation" or "test")."""
    return pool_seeds(pool, count, CLOTHED_POOL_SEEDS, CLOTHED_POOL_SIZE)


def clothed_pool_of(seed: int) -> str | None:
    """The clothed pool ``seed`` belongs to, or None."""
    return next((pool for pool, start in CLOTHED_POOL_SEEDS.items() if start <= seed < start + CLOTHED_POOL_SIZE), None)


@dataclass
class ClothedRecipe:
    seed: int
    body: body_lib.BodyParams
    garments: list
    mode: str  # layered | merged

    def to_dict(self):
        return {"seed": self.seed, "body": self.body.to_dict(), "garments": self.garments, "mode": self.mode}


def sample_clothed_recipe(seed: int) -> ClothedRecipe:
    rng = np.random.default_rng([seed, 23])
    outfit = OUTFITS[int(rng.integers(len(OUTFITS)))]
    return ClothedRecipe(seed, body_lib.sample_body_params(seed), list(outfit),
                         "merged" if rng.random() < 0.5 else "layered")


def _garment_region(body: Character, garment: str, normals: np.ndarray):
    """Which body faces a garment covers (mask), the body vertices it uses, those vertices
    offset off the skin, and the garment's faces over them."""
    parts, offset = GARMENTS[garment]
    covered = np.isin(body.parts, [PART_NAMES.index(p) for p in parts])
    if garment == "hood":  # the back and top of the head, not the face
        head = body.vertices[body.parts == PART_NAMES.index("head")]
        centre_z = (head[:, 2].min() + head[:, 2].max()) / 2
        covered &= body.vertices[:, 2] < centre_z + 0.01
    face_mask = covered[body.faces].all(1)
    faces = body.faces[face_mask]
    used = np.unique(faces)
    remap = np.full(body.n_vertices, -1)
    remap[used] = np.arange(len(used))
    vertices = body.vertices[used] + normals[used] * offset
    return face_mask, used, vertices.astype(np.float64), remap[faces]


def make_clothed(recipe: ClothedRecipe, name: str | None = None) -> Character:
    """Dress the body of ``recipe``; returns the character with its GT rig (from the body)."""
    import trimesh

    body = body_lib.make_body(recipe.body)
    normals = np.asarray(trimesh.Trimesh(body.vertices, body.faces, process=False).vertex_normals)
    pieces, weights, parts = [], [], []
    removed = np.zeros(len(body.faces), bool)
    for garment in recipe.garments:
        if garment == "skirt":
            anatomy = Anatomy(body.vertices.astype(np.float64), body.faces, body.skin_weights.astype(np.float64),
                              body.joints.astype(np.float64), body.parts)
            piece = _cloth_accessory("skirt", {"size": 1.0, "detached": True}, anatomy)
            pieces.append((piece.vertices, piece.faces))
            weights.append(piece.weights)
            parts.append(np.full(len(piece.vertices), PART_NAMES.index("pelvis")))
            continue
        covered, used, vertices, local_faces = _garment_region(body, garment, normals)
        pieces.append((vertices, local_faces))
        weights.append(body.skin_weights[used])
        parts.append(body.parts[used])
        removed |= covered
    body_faces = body.faces[~removed] if recipe.mode == "merged" else body.faces
    all_v, all_f = _concat([(body.vertices.astype(np.float64), body_faces)] + pieces)
    all_w = np.concatenate([body.skin_weights] + weights).astype(np.float32)
    all_p = np.concatenate([body.parts] + parts)
    normalised, transform = normalise(all_v)
    return Character(
        normalised, all_f, name=name or f"clothed_{recipe.seed}", transform=transform,
        parts=all_p.astype(np.int64), skin_weights=all_w,
        joints=transform.to_normalised(body.joints),
        joint_names=list(JOINT_NAMES), joint_parents=body.joint_parents,
        meta={"kind": "clothed", "recipe": recipe.to_dict(), "garments": list(recipe.garments),
              "n_body_vertices": body.n_vertices, "mode": recipe.mode})


def garment_penetration(character: Character) -> float:
    """Share of garment vertices inside the body at rest (winding number of the body > 1/2)."""
    from zpt_lib.geometry import occupancy

    n_body = character.meta["n_body_vertices"]
    body = body_lib.make_body(body_lib.BodyParams(**character.meta["recipe"]["body"]))
    # the clothed character was normalised from the body's frame: map the garments back to it
    garments = character.vertices_in_file_frame()[n_body:]
    inside = occupancy(body.vertices, body.faces, garments)
    return float(inside.mean()) if len(inside) else 0.0
