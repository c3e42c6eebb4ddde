"""Game-like characters: what real game characters look like and the stylized pool does not.

The developer set's real humanoids (Quaternius mechs, robots and astronauts, the Knight) are far
from an Anny body with cartoon proportions: chibi heads, short thick limbs, bodies built of boxes
and cylinders, mitten hands, a few hundred to a few thousand faceted vertices, a big sword or a
shield in hand, a helmet down to the shoulders. This generator makes such characters from an Anny
body, each with its GT rig:

* **proportions**: chibi (head up to about 40% of the height) or stocky; short, thick limbs;
* **body style**: ``smooth`` (the scaled body, remeshed low-poly), ``blocky`` (every body segment
  a box fitted to that segment's vertices), ``mech`` (a box torso, head and feet, cylinder limbs);
  a primitive segment is skinned rigidly to its bone, as a robot's plates are;
* **mitten hands**: the fingers pulled into the palm and the hand covered by one rounded mitt;
* **low-poly, faceted**: about 400-10,000 vertices; half of the characters flat-shaded, each face with
  its own three vertices (how a faceted model comes out of a glTF exporter);
* **held weapons, shields and helmets**: a great sword or an axe in the right hand, a round shield
  on the left forearm, a helmet that hides the neck, and some of the stylized pool's accessories.

Three pools like ``data_gen.stylized``: ``train`` and ``validation`` draw the same kinds, ``test``
adds kinds that never occur in the other two (:data:`TEST_ONLY_STYLES`, :data:`TEST_ONLY_KINDS`).
:func:`game_copy` makes a labelled game-like copy of a training body (the shape and pose modules'
training set, like the proportioned copies of ``data_gen.stylized``).

**Suited characters** (:func:`sample_suited_recipe`, pools of their own: :data:`SUITED_SEEDS`) are the
developer set's space astronauts as a generator draws them: a bulky suit (``style="suit"``: a puffed
capsule per limb segment, rounded torso and head, a ring cuff at every elbow, wrist, knee and ankle),
a collar ring, a backpack, a big animal-like head (ears, antennae or a snout) and, on most, a blaster
in the right hand. None of it is in the game-like pools' draws (which are unchanged) nor in any
training set: they are a validation pool for the shapes the real suite fails on and training never
saw (the rested decoder's misread of the red-panda astronaut, session 39).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_gen import bodies as body_lib
from data_gen import stylized
from data_gen.poses import JOINT_NAMES
from zpt_lib.character import Character
from zpt_lib.geometry import normalise
from zpt_lib.parts import PART_NAMES, parts_from_weights

TRAIN_STYLES = ["smooth", "blocky", "mech"]
TEST_ONLY_STYLES = ["capsule"]  # rounded toy-robot segments (capsules and ellipsoids)
TRAIN_KINDS = ["great_sword", "axe", "round_shield", "big_helmet", "horns", "backpack", "cape", "ears"]
TEST_ONLY_KINDS = ["hammer", "tower_shield", "bucket_helmet"]
HEADGEAR = {"big_helmet", "bucket_helmet", "horns", "ears"}
#: The suited characters' style and kinds (:func:`sample_suited_recipe`): none of them is drawn by
#: :func:`sample_game_recipe`, so the game-like pools stay what they were.
SUIT_STYLE = "suit"
SUIT_HEADS = ["ears", "antennae", "snout", None]

#: Seed ranges of the pools (disjoint from every other generator's and from each other).
POOL_SEEDS = {"train": 100_000, "validation": 105_000, "test": 110_000}
POOL_SIZE = 5_000
SUITED_SEEDS = {"train": 130_000, "validation": 135_000, "test": 140_000}

_J = {n: i for i, n in enumerate(JOINT_NAMES)}
_FINGERS = {"Left": ("LThumb", "LeftFingerBase", "LeftHandFinger1"),
            "Right": ("RThumb", "RightFingerBase", "RightHandFinger1")}


@dataclass
class GameRecipe:
    """Everything that makes one game-like character, drawn from its seed."""

    seed: int
    pool: str
    body: body_lib.BodyParams
    proportions: dict
    style: str
    faceted: bool
    target_vertices: int  # of the smooth body before faceting
    accessories: list  # of dicts: kind, size

    def to_dict(self) -> dict:
        return {"seed": self.seed, "pool": self.pool, "body": self.body.to_dict(), "proportions": self.proportions,
                "style": self.style, "faceted": self.faceted, "target_vertices": self.target_vertices,
                "accessories": self.accessories}


def game_proportions(rng: np.random.Generator) -> dict:
    """Game proportions in :func:`data_gen.stylized.bone_scales`' terms: chibi (head 2-3.5x on
    short legs: the head up to about 40% of the height) or stocky, limbs short and thick."""
    chibi = rng.random() < 0.5
    return {
        "head": round(float(rng.uniform(2.0, 3.5) if chibi else rng.uniform(1.1, 1.8)), 3),
        "arm_length": round(float(rng.uniform(0.5, 1.0)), 3),
        "leg_length": round(float(rng.uniform(0.45, 0.75) if chibi else rng.uniform(0.6, 1.0)), 3),
        "limb_thickness": round(float(rng.uniform(1.2, 2.2)), 3),
        "belly": round(float(rng.uniform(1.0, 1.6)), 3),
        "waist": 1.0,
        "hands": round(float(rng.uniform(1.3, 2.2)), 3),
        "feet": round(float(rng.uniform(1.2, 1.9)), 3),
    }


def sample_game_recipe(seed: int, pool: str) -> GameRecipe:
    """Draw a recipe for ``pool`` ("train", "validation" or "test") from ``seed`` (deterministic)."""
    if pool not in POOL_SEEDS:
        raise ValueError(f"pool must be one of {', '.join(POOL_SEEDS)}, got {pool!r}")
    rng = np.random.default_rng([seed, 23])
    test = pool == "test"
    styles = TRAIN_STYLES + (TEST_ONLY_STYLES if test else [])
    style = str(rng.choice(styles))
    kinds = TRAIN_KINDS + (TEST_ONLY_KINDS if test else [])
    chosen = [str(k) for k in rng.choice(kinds, size=int(rng.integers(1, 4)), replace=False)]
    if test and style not in TEST_ONLY_STYLES and not set(chosen) & set(TEST_ONLY_KINDS) and rng.random() < 0.5:
        chosen[0] = str(rng.choice(TEST_ONLY_KINDS))  # most test characters have something unseen
    chosen = _one_of_each(chosen)
    accessories = [{"kind": k, "size": round(float(rng.uniform(0.85, 1.3)), 3)} for k in chosen]
    faceted = bool(rng.random() < 0.5)
    # faceting triples the vertices (about six per vertex of the welded mesh), so faceted bodies start lower
    low, high = (250, 1_000) if faceted else (500, 6_500)
    target = int(np.exp(rng.uniform(np.log(low), np.log(high))))
    return GameRecipe(seed, pool, body_lib.sample_body_params(seed), game_proportions(rng), style, faceted, target,
                      accessories)


def _one_of_each(kinds):
    """One headgear and one shield at most, and nothing in a hand that holds something already."""
    out, used = [], set()
    for k in kinds:
        slot = ("head" if k in HEADGEAR else "right_hand" if k in ("great_sword", "axe", "hammer")
                else "left_arm" if k.endswith("shield") else k)
        if slot not in used:
            used.add(slot)
            out.append(k)
    return out


def pool_seeds(pool: str, count: int) -> list[int]:
    """Seeds of the first ``count`` characters of ``pool``."""
    return stylized.pool_seeds(pool, count, POOL_SEEDS, POOL_SIZE)


def suited_proportions(rng: np.random.Generator) -> dict:
    """An astronaut's proportions: a big head, short arms and legs, thick limbs, a round belly."""
    return {
        "head": round(float(rng.uniform(1.6, 2.6)), 3),
        "arm_length": round(float(rng.uniform(0.6, 0.9)), 3),
        "leg_length": round(float(rng.uniform(0.5, 0.8)), 3),
        "limb_thickness": round(float(rng.uniform(1.4, 2.0)), 3),
        "belly": round(float(rng.uniform(1.2, 1.6)), 3),
        "waist": 1.0,
        "hands": round(float(rng.uniform(1.4, 2.0)), 3),
        "feet": round(float(rng.uniform(1.3, 1.9)), 3),
    }


def sample_suited_recipe(seed: int, pool: str) -> GameRecipe:
    """Draw a suited (astronaut-like) character for ``pool`` from ``seed`` (deterministic): the suit,
    its cuffs, collar and backpack always, a head feature of :data:`SUIT_HEADS` and, on four in five,
    a blaster. Its seeds are :func:`suited_pool_seeds`'."""
    if pool not in SUITED_SEEDS:
        raise ValueError(f"pool must be one of {', '.join(SUITED_SEEDS)}, got {pool!r}")
    rng = np.random.default_rng([seed, 31])
    head = SUIT_HEADS[int(rng.integers(len(SUIT_HEADS)))]
    kinds = ["cuffs", "collar", "backpack"] + ([head] if head else []) + (["blaster"] if rng.random() < 0.8 else [])
    accessories = [{"kind": k, "size": round(float(rng.uniform(0.85, 1.3)), 3)} for k in kinds]
    faceted = bool(rng.random() < 0.5)
    return GameRecipe(seed, pool, body_lib.sample_body_params(seed), suited_proportions(rng), SUIT_STYLE, faceted,
                      0, accessories)


def suited_pool_seeds(pool: str, count: int) -> list[int]:
    """Seeds of the first ``count`` suited characters of ``pool``."""
    return stylized.pool_seeds(pool, count, SUITED_SEEDS, POOL_SIZE)


# ---------------------------------------------------------------------------------------------
# The body: scaled, mittens, then smooth or built of primitives
# ---------------------------------------------------------------------------------------------

def mitten_scales(proportions: dict) -> np.ndarray:
    """:func:`data_gen.stylized.bone_scales` with the fingers pulled into the palm (a third of
    their length along the arm, x): the hand becomes one blob for the mitt to cover."""
    s = stylized.bone_scales(proportions)
    for fingers in _FINGERS.values():
        for bone in fingers:
            s[_J[bone]] = s[_J[bone]] * [0.33, 1.0, 1.0]
    return s


#: A primitive segment: the bone it is rigid to, the bones whose vertices it covers, the joint its
#: long axis points to (None: a box on the world axes).
SEGMENTS = [("Hips", ("Hips", "LHipJoint", "RHipJoint"), None), ("Spine", ("LowerBack", "Spine"), None),
            ("Spine1", ("Spine1", "LeftShoulder", "RightShoulder"), None), ("Neck", ("Neck", "Neck1"), None),
            ("Head", ("Head",), None)]
for _side, _s in (("Left", "L"), ("Right", "R")):
    SEGMENTS += [(f"{_side}Arm", (f"{_side}Arm",), f"{_side}ForeArm"),
                 (f"{_side}ForeArm", (f"{_side}ForeArm",), f"{_side}Hand"),
                 (f"{_side}Hand", (f"{_side}Hand", *_FINGERS[_side]), None),
                 (f"{_side}UpLeg", (f"{_side}UpLeg",), f"{_side}Leg"),
                 (f"{_side}Leg", (f"{_side}Leg",), f"{_side}Foot"),
                 (f"{_side}Foot", (f"{_side}Foot", f"{_side}ToeBase"), None)]


def _frame(axis) -> np.ndarray:
    """Rows: a unit ``axis`` and two unit vectors perpendicular to it (world axes when None)."""
    if axis is None:
        return np.eye(3)
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(a, helper)
    u /= np.linalg.norm(u)
    return np.stack([a, u, np.cross(a, u)])


def _primitive(style: str, axis_given: bool, half: np.ndarray, rng):
    """A unit primitive scaled to half extents ``half`` (along the frame's rows) for ``style``."""
    import trimesh

    c = trimesh.creation
    if style == SUIT_STYLE:  # a puffed suit: fat capsules on the limbs, round torso and head
        if axis_given:
            radius = 1.1 * float(np.mean(half[1:]))
            mesh = c.capsule(height=max(2 * half[0] - 2 * radius, 1e-3), radius=radius, count=[8, 8])
            mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        else:
            mesh = c.icosphere(subdivisions=1)
            mesh.apply_scale(half * 1.1)
        return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    if style == "blocky" or (style == "mech" and not axis_given):
        mesh = c.box(extents=2 * half).subdivide()  # flat still, with a few more vertices a side
    elif style == "mech":  # a cylinder along the segment's axis (the frame's first row is x here)
        radius = float(np.mean(half[1:]))
        mesh = c.cylinder(radius=radius, height=2 * half[0], sections=int(rng.integers(6, 13)))
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    else:  # capsule: rounded ends on limbs, an ellipsoid elsewhere
        if axis_given:
            radius = float(np.mean(half[1:]))
            mesh = c.capsule(height=max(2 * half[0] - 2 * radius, 1e-3), radius=radius, count=[8, 8])
            mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        else:
            mesh = c.icosphere(subdivisions=1)
            mesh.apply_scale(half)
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)


def primitive_body(vertices, weights, joints, style: str, rng):
    """The body rebuilt of one primitive per segment (:data:`SEGMENTS`), each fitted to the
    segment's vertices (their 3rd-97th percentile extents in the segment's frame, a little bulkier;
    a limb from its joint to the next, the hands bigger) and skinned rigidly to the segment's bone. Returns ``(vertices, faces, weights)``."""
    owner = weights.argmax(1)
    pieces, piece_weights = [], []
    for bone, covered, towards in SEGMENTS:
        member = np.isin(owner, [_J[b] for b in covered])
        if member.sum() < 4:
            continue
        axis = None if towards is None else joints[_J[towards]] - joints[_J[bone]]
        frame = _frame(axis)
        local = vertices[member] @ frame.T
        lo, hi = np.percentile(local, [3, 97], axis=0)
        if towards is not None:  # a limb reaches from its joint to the next, so the segments meet
            lo[0] = min(lo[0], joints[_J[bone]] @ frame[0])
            hi[0] = max(hi[0], joints[_J[towards]] @ frame[0])
        bulk = rng.uniform(1.0, 1.15) * (1.4 if bone.endswith("Hand") else 1.0)  # fists, not fingertips
        half = np.maximum((hi - lo) / 2 * bulk, 0.01)
        v, f = _primitive(style, axis is not None, half, rng)
        pieces.append((v @ frame + ((lo + hi) / 2) @ frame, f))
        w = np.zeros((len(v), len(JOINT_NAMES)))
        w[:, _J[bone]] = 1
        piece_weights.append(w)
    v, f = stylized._concat(pieces)
    return v, f, np.concatenate(piece_weights)


def _mitts(vertices, weights, rng):
    """A rounded mitt over each hand (the hand and finger vertices' extents), rigid to the hand."""
    import trimesh

    owner = weights.argmax(1)
    pieces = []
    for side, fingers in _FINGERS.items():
        hand = vertices[np.isin(owner, [_J[f"{side}Hand"], *[_J[b] for b in fingers]])]
        if len(hand) < 4:
            continue
        lo, hi = hand.min(0), hand.max(0)
        mitt = trimesh.creation.icosphere(subdivisions=2)
        mitt.apply_scale((hi - lo) / 2 * rng.uniform(1.15, 1.35))
        v = np.asarray(mitt.vertices) + (lo + hi) / 2
        pieces.append(stylized.Piece("mitten", v, np.asarray(mitt.faces, np.int64),
                                     stylized._one_hot(len(v), f"{side}Hand"), f"{side.lower()}_hand"))
    return pieces


# ---------------------------------------------------------------------------------------------
# Held weapons, shields, helmets
# ---------------------------------------------------------------------------------------------

def make_game_accessory(spec: dict, anatomy: stylized.Anatomy) -> stylized.Piece:
    """One game accessory; the stylized pool's kinds go to :func:`data_gen.stylized.make_accessory`."""
    import trimesh

    kind, size = spec["kind"], spec["size"]
    c = trimesh.creation
    if kind in ("horns", "backpack", "cape", "ears"):
        return stylized.make_accessory({"kind": kind, "size": size, "detached": False}, anatomy)
    hand = anatomy.joint("RightHand")
    grip = (hand + anatomy.joint("RightHandFinger1")) / 2
    if kind == "great_sword":  # held upright in front of the fist, blade up to most of the body's height
        length = 0.55 * size
        parts = [stylized._place(c.box(extents=[0.05 * size, length, 0.015]), grip + [0, 0.1 + length / 2, 0.05]),
                 stylized._place(c.box(extents=[0.16 * size, 0.03, 0.04]), grip + [0, 0.09, 0.05]),
                 stylized._place(c.cylinder(radius=0.018, height=0.16, sections=8), grip + [0, 0.0, 0.05],
                                 stylized._rot([1, 0, 0], 90))]
        v, f = stylized._concat(parts)
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "RightHand"), "right_hand")
    if kind in ("axe", "hammer"):  # a haft held forward-down, a blade or a block at its top
        haft = 0.45 * size
        parts = [stylized._place(c.cylinder(radius=0.016, height=haft, sections=8), grip + [0, haft / 2 - 0.08, 0.04],
                                 stylized._rot([1, 0, 0], 90))]
        head_at = grip + [0, haft - 0.1, 0.04]
        if kind == "axe":
            parts.append(stylized._place(c.box(extents=[0.02, 0.14 * size, 0.16 * size]), head_at + [0, 0, 0.08 * size]))
        else:
            parts.append(stylized._place(c.box(extents=[0.12 * size, 0.1 * size, 0.2 * size]), head_at))
        v, f = stylized._concat(parts)
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "RightHand"), "right_hand")
    fore, wrist = anatomy.joint("LeftForeArm"), anatomy.joint("LeftHand")
    if kind in ("round_shield", "tower_shield"):  # in front of the left forearm, facing forward
        front = anatomy.part_vertices("left_lower_arm")[:, 2].max()
        centre = (fore + wrist) / 2
        centre = np.array([centre[0], centre[1], front + 0.02])
        if kind == "round_shield":
            v, f = stylized._place(c.cylinder(radius=0.16 * size, height=0.025, sections=12), centre)
        else:
            v, f = stylized._place(c.box(extents=[0.26 * size, 0.42 * size, 0.03]), centre)
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "LeftForeArm"), "left_lower_arm")
    if kind in ("big_helmet", "bucket_helmet"):  # over the head and down to the shoulders: no neck to see
        centre, half = anatomy.head
        top = centre[1] + half[1]
        bottom = anatomy.joint("Neck")[1] - 0.01
        height = (top - bottom) * 1.08
        mid = [centre[0], bottom + height / 2, centre[2]]
        if kind == "big_helmet":
            dome = c.icosphere(subdivisions=2)
            dome.apply_scale([half[0] * 1.2 * size ** 0.3, height / 2, half[2] * 1.2 * size ** 0.3])
            v, f = stylized._place(dome, mid)
        else:
            v, f = stylized._place(c.cylinder(radius=max(half[0], half[2]) * 1.15, height=height, sections=10), mid,
                                   stylized._rot([1, 0, 0], 90))
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "Head"), "head")
    if kind in SUIT_KINDS:
        return _suit_accessory(kind, size, anatomy)
    raise ValueError(f"unknown game accessory kind {kind!r}")


#: The suited characters' own accessories (:func:`_suit_accessory`; the cuffs: :func:`cuffs`).
SUIT_KINDS = ("collar", "antennae", "snout", "blaster")
#: Where the suit's cuffs sit: the joint, the segment that ends there (a cuff is its sleeve's end)
#: and the one that starts there.
_CUFFS = [(f"{side}{joint}", f"{side}{parent}", f"{side.lower()}_{part}", f"{side.lower()}_{child}")
          for side in ("Left", "Right")
          for joint, parent, part, child in (("ForeArm", "Arm", "upper_arm", "lower_arm"),
                                             ("Hand", "ForeArm", "lower_arm", "hand"),
                                             ("Leg", "UpLeg", "upper_leg", "lower_leg"),
                                             ("Foot", "Leg", "lower_leg", "foot"))]


def _ring(centre, axis, major: float, minor: float):
    """A torus about ``axis`` through ``centre``."""
    import trimesh

    ring = trimesh.creation.torus(major_radius=major, minor_radius=minor, major_sections=16, minor_sections=6)
    return stylized._place(ring, centre, _frame(axis).T[:, [1, 2, 0]])  # the torus's own axis is z


def _radius_at(points, at, axis, reach: float) -> float:
    """How far the surface ``points`` within ``reach`` of ``at`` (along ``axis``) lie off the axis."""
    rel = points - at
    near = rel[np.abs(rel @ axis) < reach]
    return float(np.percentile(np.linalg.norm(near - np.outer(near @ axis, axis), axis=1), 90)) if len(near) >= 4 else np.inf


def cuffs(size: float, anatomy: stylized.Anatomy) -> list:
    """A ring cuff at every elbow, wrist, knee and ankle of a suit, the end of the sleeve that reaches
    the joint (rigid to the upper arm, forearm, thigh, shin), as thick as the thinner of the two
    segments that meet there."""
    pieces = []
    for joint, bone, part, child in _CUFFS:
        at, start = anatomy.joint(joint), anatomy.joint(bone)
        axis = (at - start) / np.linalg.norm(at - start)
        reach = 0.25 * np.linalg.norm(at - start)
        radius = min(_radius_at(anatomy.part_vertices(p), at, axis, reach) for p in (part, child))
        radius = radius if np.isfinite(radius) else 0.04
        v, f = _ring(at - 0.1 * radius * axis, axis, radius, 0.3 * radius * size)
        pieces.append(stylized.Piece("cuff", v, f, stylized._one_hot(len(v), bone), part))
    return pieces


def _suit_accessory(kind: str, size: float, anatomy: stylized.Anatomy) -> stylized.Piece:
    """A collar ring under the head, antennae or a snout on the head, or a blaster in the right
    fist: each rigid to one bone, as the astronauts' are."""
    import trimesh

    c = trimesh.creation
    centre, half = anatomy.head
    r = float(half[0])
    if kind == "collar":  # a thick ring round the neck, on the shoulders
        neck = anatomy.joint("Neck")
        major = max(float(half[0]), float(half[2])) * 1.05
        v, f = _ring(neck + [0, 0.01, 0], [0, 1, 0], major, 0.3 * major * size)
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "Spine1"), "chest")
    if kind == "antennae":
        top = anatomy.part_vertices("head")[:, 1].max()
        parts = []
        for side in (-1, 1):
            base = np.array([centre[0] + side * 0.4 * r, top - 0.1 * r, centre[2]])
            tip = base + np.array([side * 0.4, 1.0, 0.1]) * 0.9 * r * size
            parts.append(stylized._mesh(c.cylinder(radius=0.06 * r, segment=[base, tip], sections=8)))
            parts.append(stylized._place(c.icosphere(subdivisions=1, radius=0.16 * r), tip))
        v, f = stylized._concat(parts)
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "Head"), "head")
    if kind == "snout":  # a muzzle or a beak in front of the face
        front = anatomy.part_vertices("head")[:, 2].max()
        muzzle = c.icosphere(subdivisions=2)
        muzzle.apply_scale([0.45 * r, 0.3 * r, 0.55 * r * size])
        v, f = stylized._place(muzzle, [centre[0], centre[1] - 0.25 * half[1], front + 0.2 * r * size])
        return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "Head"), "head")
    # blaster: a body along the fist's forward direction and a barrel in front of it
    hand = anatomy.joint("RightHand")
    grip = (hand + anatomy.joint("RightHandFinger1")) / 2
    length = 0.22 * size
    parts = [stylized._place(c.box(extents=[0.05 * size, 0.08 * size, length]), grip + [0, 0.03, length / 2 - 0.04]),
             stylized._place(c.cylinder(radius=0.018 * size, height=0.1 * size, sections=8),
                             grip + [0, 0.05, length - 0.04 + 0.05 * size])]
    v, f = stylized._concat(parts)
    return stylized.Piece(kind, v, f, stylized._one_hot(len(v), "RightHand"), "right_hand")


# ---------------------------------------------------------------------------------------------
# The character
# ---------------------------------------------------------------------------------------------

def facet(vertices, faces, *per_vertex):
    """Flat shading as exporters write it: every face gets its own three vertices (per-vertex
    arrays are copied along). Returns ``(vertices, faces, *per_vertex)``."""
    corners = faces.reshape(-1)
    return (vertices[corners], np.arange(len(corners)).reshape(-1, 3), *[a[corners] for a in per_vertex])


def make_game(recipe: GameRecipe, body: Character | None = None, name: str | None = None) -> Character:
    """Build the game-like character of ``recipe`` with its GT rig. ``body`` (a labelled T-posed
    body with a rig, e.g. a training body) replaces the recipe's own Anny body."""
    body = body if body is not None else body_lib.make_body(recipe.body)
    rng = np.random.default_rng([recipe.seed, 29])
    vertices, joints = stylized.scale_bones(body, mitten_scales(recipe.proportions))
    weights = body.skin_weights.astype(np.float64)
    if recipe.style == "smooth":
        vertices, faces, weights = stylized.remesh(vertices, body.faces, weights, recipe.target_vertices)
        anatomy = stylized.Anatomy(vertices, faces, weights, joints, parts_from_weights(weights, JOINT_NAMES))
        pieces = _mitts(vertices, weights, rng)
    else:
        vertices, faces, weights = primitive_body(vertices, weights, joints, recipe.style, rng)
        anatomy = stylized.Anatomy(vertices, faces, weights, joints, parts_from_weights(weights, JOINT_NAMES))
        pieces = []
    pieces += [piece for spec in recipe.accessories for piece in
               (cuffs(spec["size"], anatomy) if spec["kind"] == "cuffs" else [make_game_accessory(spec, anatomy)])]
    all_v, all_f = stylized._concat([(vertices, faces)] + [(p.vertices, p.faces) for p in pieces])
    all_w = np.concatenate([weights] + [p.weights for p in pieces])
    parts = np.concatenate([anatomy.parts] + [np.full(len(p.vertices), PART_NAMES.index(p.part)) for p in pieces])
    if recipe.faceted:
        all_v, all_f, all_w, parts = facet(all_v, all_f, all_w, parts)
    normalised, transform = normalise(all_v)
    return Character(
        normalised, all_f, name=name or f"{'suited' if recipe.style == SUIT_STYLE else 'game'}_{recipe.pool}_{recipe.seed}",
        transform=transform,
        parts=parts.astype(np.int64), skin_weights=all_w.astype(np.float32), joints=transform.to_normalised(joints),
        joint_names=list(JOINT_NAMES), joint_parents=body.joint_parents,
        meta={"kind": "game", "recipe": recipe.to_dict(), "accessories": [p.kind for p in pieces]})


#: Seeds of the game-like training copies (disjoint from every pool and from the proportioned copies').
GAME_COPY_SEED = 120_000


#: Seeds of the suited training copies (disjoint from every pool, the suited ones included).
SUITED_COPY_SEED = 145_000


def suited_copy(body: Character, index: int, copy: int) -> Character:
    """The ``copy``-th labelled suited (astronaut-like) copy of training body number ``index``
    (deterministic): a train-pool suited recipe drawn from its own seed, built on that body."""
    seed = SUITED_COPY_SEED + 16 * index + copy
    return make_game(sample_suited_recipe(seed, "train"), body=body, name=f"{body.name}_suited{copy}")


def game_copy(body: Character, index: int, copy: int) -> Character:
    """The ``copy``-th labelled game-like copy of training body number ``index`` (deterministic):
    a train-pool recipe drawn from its own seed, built on that body."""
    seed = GAME_COPY_SEED + 16 * index + copy
    return make_game(sample_game_recipe(seed, "train"), body=body, name=f"{body.name}_game{copy}")
