"""Stylized humanoids (the paper's RigNet / Mixamo roles): cartoon proportions plus accessories.

A character is an Anny body in the T-pose whose bones are scaled beyond human proportions (big
head, short or long limbs, wide belly or thin waist, big hands and feet), remeshed to another
topology and vertex count, plus accessories chosen by its recipe (hats, helmets, horns, ears, hair,
capes, skirts, wings, tails, backpacks, swords, staffs). Each accessory is a separate surface:
some float free of the body, some intersect it, a few are open shells.

Every character carries a **GT rig for evaluation only**: the body's skin weights carried over to
the new vertices, each accessory skinned to the bone it sits on (rigidly, or smoothly for capes and
skirts, as an artist would), the scaled joints, and GT parts (an accessory belongs to the part it
sits on, as the paper's hats belong to the head).

Two disjoint pools: ``train`` (rest pose only; labels never used in training) and ``test``, with
their own seed ranges and accessory kinds that never occur in training (:data:`TEST_ONLY_KINDS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_gen import bodies as body_lib
from data_gen.poses import JOINT_NAMES
from zpt_lib.character import Character
from zpt_lib.geometry import normalise
from zpt_lib.parts import PART_NAMES, parts_from_weights

#: Accessory kinds of both pools, and the kinds only the test pool has (zero-shot).
TRAIN_KINDS = ["hat", "helmet", "horns", "ears", "hair", "cape", "skirt", "wings", "tail",
               "backpack", "sword", "staff"]
TEST_ONLY_KINDS = ["crown", "shield", "antlers"]

#: Seed ranges of the pools (disjoint from each other and from the body pools). The validation
#: pool (for choosing settings) is drawn like the training pool: same accessory kinds, unseen seeds.
POOL_SEEDS = {"train": 30_000, "validation": 35_000, "test": 40_000}
POOL_SIZE = 5_000

#: Anny's vertex count: a stylized character never has it (it is always remeshed).
ANNY_VERTICES = 13_718

_J = {n: i for i, n in enumerate(JOINT_NAMES)}


@dataclass
class Recipe:
    """Everything that makes one stylized character, drawn from its seed."""

    seed: int
    pool: str
    body: body_lib.BodyParams
    proportions: dict
    accessories: list  # of dicts: kind, detached (bool), and shape parameters
    target_body_vertices: int

    def to_dict(self) -> dict:
        return {"seed": self.seed, "pool": self.pool, "body": self.body.to_dict(),
                "proportions": self.proportions, "accessories": self.accessories,
                "target_body_vertices": self.target_body_vertices}


def sample_recipe(seed: int, pool: str) -> Recipe:
    """Draw a recipe for ``pool`` ("train", "validation" or "test") from ``seed`` (deterministic)."""
    if pool not in POOL_SEEDS:
        raise ValueError(f"pool must be one of {', '.join(POOL_SEEDS)}, got {pool!r}")
    rng = np.random.default_rng([seed, 17])
    body = body_lib.sample_body_params(seed)
    proportions = random_proportions(rng)
    kinds = TRAIN_KINDS + (TEST_ONLY_KINDS if pool == "test" else [])
    n_acc = int(rng.integers(1, 5))
    chosen = list(rng.choice(kinds, size=n_acc, replace=False))
    if pool == "test" and not set(chosen) & set(TEST_ONLY_KINDS) and rng.random() < 0.5:
        chosen[0] = str(rng.choice(TEST_ONLY_KINDS))  # half the test characters wear an unseen kind
    chosen = _drop_clashes(chosen)
    accessories = [{"kind": str(k), "detached": bool(rng.random() < 0.5), "size": round(float(rng.uniform(0.8, 1.25)), 3)}
                   for k in chosen]
    target = int(np.exp(rng.uniform(np.log(1_800), np.log(26_000))))
    if abs(target - ANNY_VERTICES) < 500:
        target += 1_000
    return Recipe(seed, pool, body, proportions, accessories, target)


def random_proportions(rng: np.random.Generator) -> dict:
    """Cartoon proportions: head up to 2.5x, short or long limbs, a wide belly or a thin waist,
    big hands and feet (the factors :func:`bone_scales` applies)."""
    belly = rng.random() < 0.5
    return {
        "head": round(float(rng.uniform(1.0, 2.5) if rng.random() < 0.8 else rng.uniform(0.8, 1.2)), 3),
        "arm_length": round(float(rng.uniform(0.6, 1.35)), 3),
        "leg_length": round(float(rng.uniform(0.5, 1.2)), 3),
        "limb_thickness": round(float(rng.uniform(0.75, 1.6)), 3),
        "belly": round(float(rng.uniform(1.1, 1.7)) if belly else 1.0, 3),
        "waist": round(float(rng.uniform(0.6, 0.9)) if not belly else 1.0, 3),
        "hands": round(float(rng.uniform(1.0, 2.0)), 3),
        "feet": round(float(rng.uniform(1.0, 1.8)), 3),
    }


def proportioned_body(body: Character, proportions: dict, name: str | None = None) -> Character:
    """A labelled body with its bones scaled to ``proportions`` (no accessories, same topology),
    re-normalised, with its rig and parts carried over."""
    vertices, joints = scale_bones(body, bone_scales(proportions))
    normalised, transform = normalise(vertices)
    return Character(normalised, body.faces, name=name or body.name + "_proportioned", transform=transform,
                     parts=body.parts, skin_weights=body.skin_weights, joints=transform.to_normalised(joints),
                     joint_names=body.joint_names, joint_parents=body.joint_parents,
                     meta={"kind": "proportioned_body", "proportions": proportions})


def _drop_clashes(kinds):
    """One headgear at most (a hat on a helmet would look like a mistake)."""
    head_gear = {"hat", "helmet", "crown"}
    out, worn = [], False
    for k in kinds:
        if k in head_gear:
            if worn:
                continue
            worn = True
        out.append(k)
    return out


# ---------------------------------------------------------------------------------------------
# Proportions: per-bone scales, without scale inheritance
# ---------------------------------------------------------------------------------------------

def bone_scales(p: dict) -> np.ndarray:
    """(J, 3) per-bone scale factors (world axes; arms lie along x, legs and spine along y)."""
    s = np.ones((len(JOINT_NAMES), 3))
    t = p["limb_thickness"]
    for side in ("Left", "Right"):
        for bone in (f"{side}Arm", f"{side}ForeArm"):
            s[_J[bone]] = [p["arm_length"], t, t]
        for bone in (f"{side}UpLeg", f"{side}Leg"):
            s[_J[bone]] = [t, p["leg_length"], t]
        for bone in (f"{side}Hand", "LThumb" if side == "Left" else "RThumb", f"{side}FingerBase",
                     f"{side}HandFinger1"):
            s[_J[bone]] = p["hands"]
        for bone in (f"{side}Foot", f"{side}ToeBase"):
            s[_J[bone]] = p["feet"]
    s[_J["Head"]] = p["head"]
    s[_J["LowerBack"]] = [p["belly"] * p["waist"], 1.0, p["belly"] * p["waist"]]
    s[_J["Spine"]] = [p["belly"], 1.0, p["belly"]]
    return s


def scale_bones(body: Character, scales: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scale each bone about its joint and move the children along (no scale inheritance,
    so a wide belly does not widen the head). Returns ``(vertices, joints)``."""
    joints = body.joints.astype(np.float64)
    new = joints.copy()
    for j, p in enumerate(body.joint_parents):
        if p >= 0:
            new[j] = new[p] + scales[p] * (joints[j] - joints[p])
    v = body.vertices.astype(np.float64)
    # sum_j w_j * (new_j + s_j * (v - joint_j)), computed without a (N, J, 3) temporary per axis
    w = body.skin_weights.astype(np.float64)
    moved = w @ (new - scales * joints) + v * (w @ scales)
    return moved, new


# ---------------------------------------------------------------------------------------------
# Remeshing: another topology and vertex count
# ---------------------------------------------------------------------------------------------

def remesh(vertices, faces, weights, target: int):
    """Decimate (or subdivide, then decimate) to about ``target`` vertices; carry the weights
    over from the nearest source vertex. Returns ``(vertices, faces, weights)``."""
    import fast_simplification
    import trimesh
    from scipy.spatial import cKDTree

    if target > 0.9 * len(vertices):
        vertices, faces, attrs = trimesh.remesh.subdivide(vertices, faces, vertex_attributes={"w": weights})
        weights = attrs["w"]
    reduction = 1.0 - target / len(vertices)
    new_v, new_f = fast_simplification.simplify(vertices.astype(np.float32), faces.astype(np.int64),
                                                target_reduction=float(np.clip(reduction, 0.0, 0.98)))
    used = np.unique(new_f)  # drop vertices the simplifier left unreferenced
    remap = np.full(len(new_v), -1)
    remap[used] = np.arange(len(used))
    new_v, new_f = new_v[used], remap[new_f]
    _, nearest = cKDTree(vertices).query(new_v)
    return new_v.astype(np.float64), new_f.astype(np.int64), weights[nearest]


# ---------------------------------------------------------------------------------------------
# Accessories
# ---------------------------------------------------------------------------------------------

@dataclass
class Anatomy:
    """Landmarks of a (scaled) body that accessories are placed by."""

    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    joints: np.ndarray
    parts: np.ndarray

    def part_vertices(self, *names):
        return self.vertices[np.isin(self.parts, [PART_NAMES.index(n) for n in names])]

    def joint(self, name):
        return self.joints[_J[name]]

    @property
    def head(self):
        h = self.part_vertices("head")
        return (h.min(0) + h.max(0)) / 2, (h.max(0) - h.min(0)) / 2  # centre, half extents


@dataclass
class Piece:
    """One accessory surface with its GT skinning."""

    kind: str
    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray  # (n, J)
    part: str


def _one_hot(n, bone):
    w = np.zeros((n, len(JOINT_NAMES)))
    w[:, _J[bone]] = 1
    return w


def _smooth_weights(points, anatomy: Anatomy, bones):
    """Weights of the nearest body vertex, restricted to ``bones`` and renormalised."""
    from scipy.spatial import cKDTree

    cols = [_J[b] for b in bones]
    _, nearest = cKDTree(anatomy.vertices).query(points)
    w = np.zeros((len(points), len(JOINT_NAMES)))
    w[:, cols] = anatomy.weights[nearest][:, cols]
    total = w.sum(1, keepdims=True)
    w[total[:, 0] < 1e-6, cols[0]] = 1
    return w / w.sum(1, keepdims=True)


def _mesh(m, transform=None):
    import trimesh

    m = m.copy() if isinstance(m, trimesh.Trimesh) else m
    if transform is not None:
        m.apply_transform(transform)
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


def _concat(parts):
    vs, fs, off = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


def _place(m, position, rotation=None):
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    t[:3, 3] = position
    return _mesh(m, t)


def _rot(axis, degrees):
    import trimesh

    return trimesh.transformations.rotation_matrix(np.radians(degrees), axis)[:3, :3]


def _slab(grid: np.ndarray, normal_offset: np.ndarray):
    """A thin closed solid from a (U, V, 3) grid of points and an offset (U, V, 3) between its two
    faces: capes, skirts and wings are thin solids, so occupancy sees them."""
    u, v = grid.shape[:2]
    front, back = grid.reshape(-1, 3), (grid + normal_offset).reshape(-1, 3)
    idx = np.arange(u * v).reshape(u, v)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    n = u * v
    faces = [tri, tri[:, ::-1] + n]
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[::-1, -1][1:], idx[0, ::-1][1:-1]])
    a, b = ring, np.roll(ring, -1)
    faces.append(np.stack([a, b, b + n], 1))
    faces.append(np.stack([a, b + n, a + n], 1))
    return np.concatenate([front, back]), np.concatenate(faces)


def make_accessory(spec: dict, anatomy: Anatomy) -> Piece:
    """Build one accessory from its recipe entry, placed on the scaled body."""
    import trimesh

    kind, size, detached = spec["kind"], spec["size"], spec["detached"]
    centre, half = anatomy.head
    r = float(half[0])  # head half width
    top = anatomy.part_vertices("head")[:, 1].max()
    gap = 0.015 if detached else -0.01
    c = trimesh.creation
    if kind == "hat":
        brim = _place(c.cylinder(radius=1.5 * r * size, height=0.02, sections=48), [centre[0], top - 0.25 * r + gap, centre[2]],
                      _rot([1, 0, 0], 90))
        crown = _place(c.cylinder(radius=0.85 * r, height=1.1 * r * size, sections=48),
                       [centre[0], top + 0.25 * r + gap, centre[2]], _rot([1, 0, 0], 90))
        v, f = _concat([brim, crown])
        return Piece(kind, v, f, _one_hot(len(v), "Head"), "head")
    if kind == "helmet":
        dome = c.icosphere(subdivisions=3, radius=1.0)
        v, f = _mesh(dome)
        keep = v[f].mean(1)[:, 1] > -0.25  # an open dome
        f = f[keep]
        v = v * (half * (1.12 if detached else 1.05) * size ** 0.3) + centre + [0, 0.05 * r, 0]
        return Piece(kind, v, f, _one_hot(len(v), "Head"), "head")
    if kind in ("horns", "antlers", "ears"):
        parts = []
        for side in (-1, 1):
            base = centre + [side * 0.7 * r, 0.6 * half[1], 0]
            if kind == "horns":
                parts.append(_place(c.cone(radius=0.25 * r, height=1.2 * r * size, sections=24), base,
                                    _rot([0, 0, 1], -side * 35) @ _rot([1, 0, 0], -90)))
            elif kind == "ears":
                ear = c.icosphere(subdivisions=2, radius=1.0)
                ear.apply_scale([0.12 * r, 0.55 * r * size, 0.35 * r])
                parts.append(_place(ear, centre + [side * (1.0 * r + (0.1 * r if detached else 0)), 0.3 * half[1], 0],
                                    _rot([0, 0, 1], side * 25)))
            else:  # antlers: a beam with two tines
                beam_dir = np.array([side * 0.6, 1.0, -0.2])
                for start, d, length in [(base, beam_dir, 1.8 * r), (base + 0.6 * r * beam_dir, [side * 1.0, 0.6, 0.3], 0.9 * r),
                                         (base + 1.2 * r * beam_dir, [side * 0.2, 1.0, 0.5], 0.8 * r)]:
                    d = np.asarray(d, float) / np.linalg.norm(d)
                    cyl = c.cylinder(radius=0.07 * r, segment=[start, start + d * length * size], sections=12)
                    parts.append(_mesh(cyl))
        v, f = _concat(parts)
        return Piece(kind, v, f, _one_hot(len(v), "Head"), "head")
    if kind == "crown":
        ring = _place(c.annulus(r_min=0.75 * r, r_max=0.85 * r, height=0.35 * r, sections=48),
                      [centre[0], top - 0.1 * r + gap, centre[2]], _rot([1, 0, 0], 90))
        spikes = [_place(c.cone(radius=0.12 * r, height=0.5 * r * size, sections=12),
                         [centre[0] + 0.8 * r * np.cos(a), top + 0.05 * r + gap, centre[2] + 0.8 * r * np.sin(a)],
                         _rot([1, 0, 0], -90)) for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
        v, f = _concat([ring] + spikes)
        return Piece(kind, v, f, _one_hot(len(v), "Head"), "head")
    if kind == "hair":
        import trimesh as tm

        head_ids = np.flatnonzero(anatomy.parts == PART_NAMES.index("head"))
        mesh = tm.Trimesh(anatomy.vertices, anatomy.faces, process=False)
        normals = mesh.vertex_normals
        sel = np.zeros(len(anatomy.vertices), bool)
        hv = anatomy.vertices[head_ids]
        sel[head_ids[(hv[:, 1] > centre[1] - 0.1 * half[1]) & (hv[:, 2] < centre[2] + 0.35 * half[2])]] = True
        faces = anatomy.faces[sel[anatomy.faces].all(1)]
        used = np.unique(faces)
        remap = np.full(len(sel), -1)
        remap[used] = np.arange(len(used))
        v = anatomy.vertices[used] + normals[used] * (0.12 if detached else 0.06) * r * size
        return Piece(kind, v, remap[faces], _one_hot(len(v), "Head"), "head")
    torso = anatomy.part_vertices("chest", "spine", "abdomen")
    back_z = torso[:, 2].min()
    chest_y = anatomy.joint("Spine1")[1]
    if kind == "backpack":
        box = c.box(extents=[0.18 * size, 0.2 * size, 0.08 * size])
        v, f = _place(box, [0, chest_y - 0.03, back_z - 0.04 + (-0.015 if detached else 0.01)])
        return Piece(kind, v, f, _one_hot(len(v), "Spine1"), "chest")
    if kind == "wings":
        parts = []
        for side in (-1, 1):
            uu, vv = np.meshgrid(np.linspace(0, 1, 12), np.linspace(-1, 1, 8), indexing="ij")
            span, height = 0.3 * size, 0.2 * size
            x = side * (0.03 + span * uu)
            # an elliptic outline that sweeps up toward the tip, with a scalloped trailing edge
            outline = np.sqrt(np.clip(1 - uu ** 2, 0.02, None)) * (1 + 0.15 * np.sin(9 * uu) * (vv < 0))
            y = chest_y + 0.08 + 0.2 * uu ** 1.5 + height * vv * outline
            z = back_z - (0.04 if detached else 0.0) - 0.08 * uu
            grid = np.stack([x, y, z], -1)
            parts.append(_slab(grid, np.broadcast_to([0, 0, -0.012], grid.shape)))
        v, f = _concat(parts)
        return Piece(kind, v, f, _one_hot(len(v), "Spine1"), "chest")
    if kind == "tail":
        hips = anatomy.joint("Hips")
        pts = [hips + [0, -0.02, back_z * 0.3 - 0.04]]
        for k in range(1, 6):
            pts.append(pts[-1] + np.array([0.0, -0.03 + 0.03 * k, -0.06]) * size)
        segs = [_mesh(c.cylinder(radius=0.025 * (1 - 0.12 * k), segment=[pts[k], pts[k + 1]], sections=12))
                for k in range(len(pts) - 1)]
        segs.append(_place(c.icosphere(subdivisions=2, radius=0.03), pts[-1]))
        v, f = _concat(segs)
        return Piece(kind, v, f, _one_hot(len(v), "Hips"), "pelvis")
    if kind in ("cape", "skirt"):
        return _cloth_accessory(kind, spec, anatomy)
    if kind in ("sword", "staff", "shield"):
        hand = anatomy.joint("RightHand" if kind == "sword" else "LeftHand")
        fingers = anatomy.joint("RightHandFinger1" if kind == "sword" else "LeftHandFinger1")
        grip = (hand + fingers) / 2 + [0, -0.005, 0.0]
        if kind == "sword":
            blade = c.box(extents=[0.012, 0.03, 0.45 * size])
            guard = c.box(extents=[0.02, 0.09, 0.02])
            handle = c.cylinder(radius=0.012, height=0.09, sections=12)
            v, f = _concat([_place(blade, grip + [0, 0, 0.27 * size]), _place(guard, grip + [0, 0, 0.04]),
                            _place(handle, grip)])
            return Piece(kind, v, f, _one_hot(len(v), "RightHand"), "right_hand")
        if kind == "staff":
            v, f = _place(c.cylinder(radius=0.012 * size, height=0.75 * size, sections=16), grip + [0, 0.05, 0],
                          _rot([1, 0, 0], 90))
            return Piece(kind, v, f, _one_hot(len(v), "LeftHand"), "left_hand")
        fore = anatomy.joint("LeftForeArm")
        mid = (fore + hand) / 2
        v, f = _place(c.cylinder(radius=0.09 * size, height=0.015, sections=32), mid + [0, 0, 0.06 + (0.02 if detached else 0)])
        return Piece(kind, v, f, _one_hot(len(v), "LeftForeArm"), "left_lower_arm")
    raise ValueError(f"unknown accessory kind {kind!r}")


def _cloth_accessory(kind, spec, anatomy: Anatomy) -> Piece:
    """A cape (a sheet hanging behind the back) or a skirt (a flared tube around the hips), as thin
    solids, skinned smoothly to the torso or hip bones."""
    size = spec["size"]
    if kind == "cape":
        torso = anatomy.part_vertices("chest", "spine", "abdomen", "pelvis")
        width = np.ptp(torso[:, 0]) * 0.6
        top = anatomy.joint("Neck")[1] - 0.02
        bottom = max(0.05, anatomy.joint("LeftLeg")[1] * (1.3 - 0.4 * size))
        back = torso[:, 2].min() - (0.03 if spec["detached"] else 0.01)
        uu, vv = np.meshgrid(np.linspace(-1, 1, 14), np.linspace(0, 1, 18), indexing="ij")
        x = uu * width * (1 + 0.35 * vv)
        y = top - vv * (top - bottom)
        z = back + 0.06 * uu ** 2 - 0.05 * vv
        grid = np.stack([x, y, z], -1)
        v, f = _slab(grid, np.broadcast_to([0, 0, -0.01], grid.shape))
        bones = ["Spine1", "Spine", "LowerBack", "Hips", "LeftShoulder", "RightShoulder"]
        return Piece(kind, v, f, _smooth_weights(v, anatomy, bones), "chest")
    hips = anatomy.joint("Hips")
    top_y = hips[1] + 0.03
    bottom_y = max(0.04, anatomy.joint("LeftLeg")[1] + 0.05 - 0.1 * (size - 1))
    region = anatomy.part_vertices("pelvis", "left_upper_leg", "right_upper_leg", "abdomen")
    angles = np.linspace(0, 2 * np.pi, 40)
    heights = np.linspace(top_y, bottom_y, 10)
    radius = []
    for y in heights:  # wide enough to clear the body at each height, flaring down
        band = region[np.abs(region[:, 1] - y) < 0.03]
        rad = np.linalg.norm(band[:, [0, 2]] - hips[[0, 2]], axis=1).max() if len(band) else 0.12
        radius.append(rad)
    radius = np.maximum.accumulate(np.asarray(radius)) + 0.012 + np.linspace(0, 0.05 * size, len(heights))
    x = hips[0] + np.cos(angles)[:, None] * radius[None, :]
    z = hips[2] + np.sin(angles)[:, None] * radius[None, :] * 0.8
    y = np.broadcast_to(heights[None, :], x.shape)
    grid = np.stack([x, y, z], -1)
    outward = np.stack([np.cos(angles)[:, None] * np.ones_like(radius), 0 * x, np.sin(angles)[:, None] * 0.8 * np.ones_like(radius)], -1)
    v, f = _slab(grid, outward * 0.008)
    return Piece(kind, v, f, _smooth_weights(v, anatomy, ["Hips", "LeftUpLeg", "RightUpLeg"]), "pelvis")


# ---------------------------------------------------------------------------------------------
# The character
# ---------------------------------------------------------------------------------------------

def make_stylized(recipe: Recipe, name: str | None = None) -> Character:
    """Build the stylized character of ``recipe`` with its GT rig (see the module docstring)."""
    body = body_lib.make_body(recipe.body)
    vertices, joints = scale_bones(body, bone_scales(recipe.proportions))
    vertices, faces, weights = remesh(vertices, body.faces, body.skin_weights.astype(np.float64),
                                      recipe.target_body_vertices)
    anatomy = Anatomy(vertices, faces, weights, joints, parts_from_weights(weights, JOINT_NAMES))
    pieces = [make_accessory(spec, anatomy) for spec in recipe.accessories]
    all_v, all_f = _concat([(vertices, faces)] + [(p.vertices, p.faces) for p in pieces])
    all_w = np.concatenate([weights] + [p.weights for p in pieces]).astype(np.float32)
    parts = np.concatenate([anatomy.parts] + [np.full(len(p.vertices), PART_NAMES.index(p.part)) for p in pieces])
    normalised, transform = normalise(all_v)
    sizes = [len(vertices)] + [len(p.vertices) for p in pieces]
    return Character(
        normalised, all_f, name=name or f"stylized_{recipe.pool}_{recipe.seed}", transform=transform,
        parts=parts.astype(np.int64), skin_weights=all_w, joints=transform.to_normalised(joints),
        joint_names=list(JOINT_NAMES), joint_parents=body.joint_parents,
        meta={"kind": "stylized", "recipe": recipe.to_dict(),
              "accessories": [p.kind for p in pieces], "component_sizes": sizes})


def pool_seeds(pool: str, count: int, starts: dict = POOL_SEEDS, size: int = POOL_SIZE) -> list[int]:
    """Seeds of the first ``count`` characters of ``pool``: disjoint ranges for train, validation and
    test (``starts``: each pool's first seed, of this generator or another's)."""
    if pool not in starts:
        raise ValueError(f"pool must be one of {', '.join(starts)}, got {pool!r}")
    if count > size:
        raise ValueError(f"a pool holds at most {size} characters, asked for {count}")
    return list(range(starts[pool], starts[pool] + count))

