"""A procedural articulated quadruped (the paper's SMAL role; design section 2).

SMAL cannot be shipped, so four-legged bodies are built here: a named 21-joint skeleton (pelvis,
spine, chest, neck, head, jaw, a three-joint tail, four legs of three segments each) in a standing
rest pose, a smooth organic surface around it, skin weights and GT parts.

* **Surface.** Every segment of the skeleton carries a tapered capsule (the torso two, plus a
  belly; the head an ellipsoid-like pair and a snout; ears as thin cones). Their distance
  fields are merged by a smooth minimum (log-sum-exp), so limbs blend into the body as on an
  animal, and the zero level set is meshed by marching cubes: one closed, watertight surface.
* **Skin weights.** A vertex is weighted to the bones of the capsules it lies near, by the same
  smooth minimum (a softmax of minus the capsule distances), so weights blend where the capsules
  meet, at the joints; the 4 largest are kept.
* **Parts.** ``zpt_lib.parts.QUADRUPED_PART_NAMES`` (18): the argmax of the skin weights summed per part,
  as for humans (``zpt_lib.parts.parts_from_weights``).

Shape parameters (:class:`QuadrupedParams`) are drawn around species presets: cat-, dog- and
horse-like bodies (and blends of them) for training; hippo-like bodies (heavy, short-legged, big
head) are held out for testing, as the paper's hippos were. Frame as for humans: x = the animal's
left, y = up, z = forward (the head points to +z); feet on y = 0, height 1 once normalised.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from zpt_lib.character import Character
from zpt_lib.geometry import normalise
from zpt_lib.parts import QUADRUPED_LEGS as _LEGS
from zpt_lib.parts import QUADRUPED_PART_NAMES, parts_from_weights

#: The quadruped skeleton, parents first: (joint, parent). A joint's rotation moves the segment
#: that starts at it (and everything after it).
_SKELETON = [
    ("pelvis", None), ("spine", "pelvis"), ("chest", "spine"), ("neck", "chest"), ("head", "neck"),
    ("jaw", "head"), ("tail1", "pelvis"), ("tail2", "tail1"), ("tail3", "tail2"),
    *[(f"{end}_{side}_{seg}", parent if seg == "upper" else f"{end}_{side}_{prev}")
      for end, parent in (("front", "chest"), ("back", "pelvis")) for side in ("left", "right")
      for seg, prev in (("upper", None), ("lower", "upper"), ("foot", "lower"))],
]
QUADRUPED_JOINT_NAMES = [name for name, _ in _SKELETON]
QUADRUPED_PARENTS = np.array([-1 if p is None else QUADRUPED_JOINT_NAMES.index(p) for _, p in _SKELETON])
_J = {n: i for i, n in enumerate(QUADRUPED_JOINT_NAMES)}

QUADRUPED_K = len(QUADRUPED_PART_NAMES)

#: Joint -> part (the merge table): the jaw and the ears belong to the head, the tail joints to the tail.
QUADRUPED_BONE_TO_PART = {
    "pelvis": "pelvis", "spine": "spine", "chest": "chest", "neck": "neck", "head": "head", "jaw": "head",
    "tail1": "tail", "tail2": "tail", "tail3": "tail",
    **{f"{leg}_{seg}": f"{leg}_{part}" for leg in _LEGS
       for seg, part in (("upper", "upper_leg"), ("lower", "lower_leg"), ("foot", "foot"))},
}


@dataclass
class QuadrupedParams:
    """One animal's proportions, in metres before normalisation (only ratios survive it)."""

    species: str  # the preset it was drawn around ("cat", "dog", "horse", "hippo" or "a+b" for a blend)
    body_length: float  # hip joint to shoulder joint
    leg_length: float  # shoulder joint to the ground
    torso_radius: float
    belly: float  # extra belly radius below the spine, as a share of the torso radius
    neck_length: float
    neck_angle: float  # degrees above the horizontal
    head_radius: float
    snout_length: float
    snout_radius: float  # as a share of the head radius
    ear_length: float
    tail_length: float
    tail_radius: float
    tail_angle: float  # degrees below the horizontal, backwards
    leg_radius: float

    def to_dict(self) -> dict:
        return asdict(self)


#: Species presets: (low, high) per parameter. Hippos are the held-out test species.
SPECIES = {
    "cat": dict(body_length=(0.30, 0.38), leg_length=(0.20, 0.26), torso_radius=(0.065, 0.08), belly=(0.0, 0.15),
                neck_length=(0.07, 0.10), neck_angle=(30, 45), head_radius=(0.050, 0.060),
                snout_length=(0.025, 0.04), snout_radius=(0.45, 0.55), ear_length=(0.035, 0.05),
                tail_length=(0.25, 0.32), tail_radius=(0.012, 0.016), tail_angle=(-10, 25), leg_radius=(0.022, 0.028)),
    "dog": dict(body_length=(0.42, 0.55), leg_length=(0.32, 0.45), torso_radius=(0.09, 0.12), belly=(0.0, 0.2),
                neck_length=(0.12, 0.18), neck_angle=(30, 50), head_radius=(0.065, 0.085),
                snout_length=(0.07, 0.12), snout_radius=(0.45, 0.6), ear_length=(0.04, 0.08),
                tail_length=(0.18, 0.30), tail_radius=(0.018, 0.025), tail_angle=(-30, 20), leg_radius=(0.030, 0.040)),
    "horse": dict(body_length=(0.75, 0.90), leg_length=(0.80, 0.95), torso_radius=(0.20, 0.24), belly=(0.05, 0.25),
                  neck_length=(0.45, 0.60), neck_angle=(45, 60), head_radius=(0.10, 0.12),
                  snout_length=(0.25, 0.32), snout_radius=(0.55, 0.65), ear_length=(0.07, 0.10),
                  tail_length=(0.40, 0.55), tail_radius=(0.035, 0.045), tail_angle=(40, 60), leg_radius=(0.055, 0.07)),
    "hippo": dict(body_length=(0.95, 1.15), leg_length=(0.35, 0.45), torso_radius=(0.38, 0.45), belly=(0.25, 0.4),
                  neck_length=(0.22, 0.30), neck_angle=(5, 20), head_radius=(0.24, 0.28),
                  snout_length=(0.22, 0.30), snout_radius=(0.75, 0.9), ear_length=(0.04, 0.06),
                  tail_length=(0.25, 0.35), tail_radius=(0.04, 0.05), tail_angle=(40, 60), leg_radius=(0.12, 0.15)),
}
TRAIN_SPECIES = ["cat", "dog", "horse"]
TEST_SPECIES = ["hippo"]

#: Seed ranges of the quadruped pools (disjoint from every human pool). Validation animals are
#: hippos like the test pool's (an unseen species), from seeds of their own.
QUADRUPED_SEEDS = {"train": 60_000, "validation": 65_000, "test": 70_000}

#: Training animals: every length is scaled by exp(U(-w, w)) around its preset, and the neck
#: angle moved by up to ``PROPORTION_JITTER["neck_angle"]`` degrees. Three narrow presets alone
#: gave a decoder that fits its training animals and nothing else (parts 41% on unseen stylized
#: hippos); jittered proportions are the quadruped counterpart of the human bodies' proportion
#: copies. A half-width of 0.45 took hippo bodies' parts to 26% only, 0.75 to 83%
#: (benchmarks/results/parts_quadruped_jitter075.json): a few training animals then reach
#: hippo-like girth, as the paper's SMAL training families include heavy cows, but none is a
#: hippo (tests/test_quadrupeds.py checks both).
PROPORTION_JITTER = {"lengths": 0.75, "neck_angle": 15.0}


def sample_quadruped_params(seed: int, pool: str = "train") -> QuadrupedParams:
    """Proportions for one animal: a training species, or a blend of two, with jittered
    proportions (train, see :data:`PROPORTION_JITTER`); a hippo (validation, test)."""
    if pool not in QUADRUPED_SEEDS:
        raise ValueError(f"pool must be one of {sorted(QUADRUPED_SEEDS)}, got {pool!r}")
    rng = np.random.default_rng([seed, 11])
    if pool in ("validation", "test"):
        names, mix = ["hippo", "hippo"], 0.0
    else:
        names = list(rng.choice(TRAIN_SPECIES, 2))
        mix = float(rng.uniform(0, 1)) if rng.uniform() < 0.4 and names[0] != names[1] else 0.0
    values = {}
    for key in SPECIES["cat"]:
        a, b = (rng.uniform(*SPECIES[n][key]) for n in names)
        values[key] = float((1 - mix) * a + mix * b)
    if pool == "train":
        jitter = np.random.default_rng([seed, 12])  # its own stream: the presets' draws stay as they were
        for key in values:
            if key == "neck_angle":
                values[key] += float(jitter.uniform(-1, 1) * PROPORTION_JITTER["neck_angle"])
            elif key != "tail_angle":
                values[key] *= float(np.exp(jitter.uniform(-1, 1) * PROPORTION_JITTER["lengths"]))
    species = names[0] if mix == 0.0 else f"{names[0]}+{names[1]}"
    return QuadrupedParams(species=species, **values)


def quadruped_pool_seeds(pool: str, count: int) -> list[int]:
    return [QUADRUPED_SEEDS[pool] + i for i in range(count)]


# ---------------------------------------------------------------------------------------------
# The skeleton in its rest pose (standing) and the capsules around it
# ---------------------------------------------------------------------------------------------

def rest_joints(p: QuadrupedParams) -> np.ndarray:
    """Joint positions (21, 3) of the standing animal, in metres, feet on y = 0."""
    j = np.zeros((len(QUADRUPED_JOINT_NAMES), 3))
    back_y = p.leg_length + 0.35 * p.torso_radius  # the leg joints sit inside the torso
    j[_J["pelvis"]] = [0, back_y, -p.body_length / 2]
    j[_J["spine"]] = [0, back_y + 0.05 * p.torso_radius, 0]
    j[_J["chest"]] = [0, back_y, p.body_length / 2]
    a = np.radians(p.neck_angle)
    j[_J["neck"]] = j[_J["chest"]] + [0, 0.35 * p.torso_radius, 0.45 * p.torso_radius]
    j[_J["head"]] = j[_J["neck"]] + p.neck_length * np.array([0, np.sin(a), np.cos(a)])
    j[_J["jaw"]] = j[_J["head"]] + [0, -0.45 * p.head_radius, 0.35 * p.head_radius]
    t = np.radians(p.tail_angle)
    j[_J["tail1"]] = j[_J["pelvis"]] + [0, 0.25 * p.torso_radius, -1.0 * p.torso_radius]
    step = p.tail_length / 3 * np.array([0, -np.sin(t), -np.cos(t)])
    j[_J["tail2"]] = j[_J["tail1"]] + step
    j[_J["tail3"]] = j[_J["tail2"]] + step
    for leg in _LEGS:
        end, side = leg.split("_")
        x = (1 if side == "left" else -1) * 0.55 * p.torso_radius
        top = j[_J["chest" if end == "front" else "pelvis"]] + [x, -0.35 * p.torso_radius, 0]
        h = top[1]
        # elbows straight under the shoulder, hind knees forward and hocks back, as on a dog or a horse
        knee_z, ankle_z = (0.0, -0.02) if end == "front" else (0.08, -0.06)
        j[_J[f"{leg}_upper"]] = top
        j[_J[f"{leg}_lower"]] = top + [0, -0.45 * h, knee_z * p.leg_length]
        j[_J[f"{leg}_foot"]] = top + [0, -0.85 * h, ankle_z * p.leg_length]
    return j


@dataclass
class Capsule:
    """A tapered capsule from ``a`` (radius ``ra``) to ``b`` (radius ``rb``), moved by joint ``bone``."""

    a: np.ndarray
    b: np.ndarray
    ra: float
    rb: float
    bone: int


def capsules(p: QuadrupedParams, joints: np.ndarray) -> list:
    """The capsules that make the animal's surface, each with the bone that moves it."""
    j = lambda name: joints[_J[name]]  # noqa: E731
    r, caps = p.torso_radius, []
    add = lambda a, b, ra, rb, bone: caps.append(Capsule(np.asarray(a, float), np.asarray(b, float), ra, rb, _J[bone]))  # noqa: E731
    # the torso in three pieces, each centred on its joint, so a bend of the back moves each third
    rear, front = (j("pelvis") + j("spine")) / 2, (j("spine") + j("chest")) / 2
    add(j("pelvis") - [0, 0, 0.25 * r], rear, 0.9 * r, 0.97 * r, "pelvis")
    add(rear, front, 0.97 * r, r, "spine")
    add(front, j("chest") + [0, 0, 0.2 * r], r, 1.05 * r, "chest")
    add(j("spine") - [0, p.belly * r, 0], j("chest") - [0, 0.5 * p.belly * r, 0], 0.8 * r, 0.8 * r, "spine")
    add(j("chest"), j("neck"), 0.9 * r, 0.6 * r, "chest")
    add(j("neck"), j("head"), 0.6 * r, 0.75 * p.head_radius, "neck")
    snout_tip = j("head") + [0, -0.25 * p.head_radius, p.head_radius + p.snout_length]
    add(j("head") - [0, 0, 0.2 * p.head_radius], j("head") + [0, 0, 0.3 * p.head_radius],
        p.head_radius, 0.95 * p.head_radius, "head")
    add(j("head"), snout_tip, 0.8 * p.head_radius * p.snout_radius / 0.6, p.snout_radius * p.head_radius, "head")
    jaw_tip = snout_tip + [0, -0.35 * p.snout_radius * p.head_radius, -0.1 * p.snout_length]
    add(j("jaw"), jaw_tip, 0.5 * p.snout_radius * p.head_radius, 0.4 * p.snout_radius * p.head_radius, "jaw")
    for side in (1, -1):
        base = j("head") + [side * 0.55 * p.head_radius, 0.6 * p.head_radius, -0.1 * p.head_radius]
        tip = base + p.ear_length * np.array([side * 0.35, 0.9, -0.25])
        add(base, tip, 0.3 * p.head_radius, 0.05 * p.head_radius, "head")
    tail_end = j("tail3") + (j("tail3") - j("tail2"))
    add(j("tail1"), j("tail2"), p.tail_radius * 1.3, p.tail_radius, "tail1")
    add(j("tail2"), j("tail3"), p.tail_radius, 0.85 * p.tail_radius, "tail2")
    add(j("tail3"), tail_end, 0.85 * p.tail_radius, 0.6 * p.tail_radius, "tail3")
    for leg in _LEGS:
        rl = p.leg_radius * (1.0 if leg.startswith("back") else 0.9)
        upper, lower, foot = j(f"{leg}_upper"), j(f"{leg}_lower"), j(f"{leg}_foot")
        ground = np.array([foot[0], 0.7 * rl, foot[2] + 1.2 * rl])
        add(upper, lower, 1.5 * rl, rl, f"{leg}_upper")
        add(lower, foot, rl, 0.8 * rl, f"{leg}_lower")
        add(foot, ground, 0.8 * rl, 0.7 * rl, f"{leg}_foot")
    return caps


def capsule_distances(points: np.ndarray, caps: list) -> np.ndarray:
    """Signed distance (n, C) of each point to each tapered capsule (an approximation that is
    exact for equal radii and close for gentle tapers: all the level set needs)."""
    out = np.empty((len(points), len(caps)))
    for c, cap in enumerate(caps):
        ab = cap.b - cap.a
        t = np.clip((points - cap.a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
        nearest = cap.a + t[:, None] * ab
        out[:, c] = np.linalg.norm(points - nearest, axis=1) - (cap.ra + t * (cap.rb - cap.ra))
    return out


def smooth_min(distances: np.ndarray, k: float) -> np.ndarray:
    """The log-sum-exp smooth minimum over the last axis: capsules blend within about ``k``."""
    low = distances.min(axis=-1, keepdims=True)
    return low[..., 0] - k * np.log(np.exp(-(distances - low) / k).sum(axis=-1))


def make_quadruped(params: QuadrupedParams, name: str = "quadruped", resolution: int = 96) -> Character:
    """Build one standing, normalised quadruped with its GT rig (parts, skin weights, joints).

    ``resolution``: marching-cubes cells along the longest side of the bounding box.
    """
    joints = rest_joints(params)
    vertices, faces, weights = mesh_capsules(capsules(params, joints), blend_width(params), resolution)
    return rigged_character(vertices, faces, weights, joints, name, {"kind": "quadruped", **params.to_dict()})


def blend_width(params: QuadrupedParams) -> float:
    """The smooth minimum's ``k``: a fraction of the limbs' thickness."""
    return 0.12 * params.leg_radius


def mesh_capsules(caps: list, k: float, resolution: int = 96):
    """The smooth union of ``caps`` meshed by marching cubes, with its skin weights:
    ``(vertices (n, 3) in metres, faces (m, 3), weights (n, J))``. One closed surface, flat soles."""
    from skimage.measure import marching_cubes

    ends = np.concatenate([np.stack([c.a, c.b]) for c in caps])
    pad = max(max(c.ra, c.rb) for c in caps) + 2 * k
    lo, hi = ends.min(0) - pad, ends.max(0) + pad
    lo[1] = -0.01  # nothing below the ground
    step = (hi - lo).max() / resolution
    caps = [at_least_one_cell_thick(c, step) for c in caps]
    axes = [np.arange(lo[d], hi[d] + step, step) for d in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    field = smooth_min(capsule_distances(grid, caps), k).reshape([len(a) for a in axes])
    field = np.maximum(field, -grid[:, 1].reshape(field.shape))  # flat soles at y = 0
    field[[0, -1]], field[:, [0, -1]], field[:, :, [0, -1]] = 1.0, 1.0, 1.0  # a closed surface
    vertices, faces, _, _ = marching_cubes(field, level=0.0, spacing=(step,) * 3)
    vertices = vertices + lo
    return vertices, faces.astype(np.int64), skin_weights(vertices, caps, len(QUADRUPED_JOINT_NAMES), k)


def at_least_one_cell_thick(cap: Capsule, step: float) -> Capsule:
    """``cap`` with both radii at least one grid cell: a thinner tip (an ear, a tail end, the leg
    of a spindly jittered animal) falls between the grid points and marching cubes leaves it as
    loose fragments or drops it."""
    return replace(cap, ra=max(cap.ra, step), rb=max(cap.rb, step))


def rigged_character(vertices, faces, weights, joints, name: str, meta: dict) -> Character:
    """Normalise a quadruped mesh (metres) and attach its GT rig: parts from the weights."""
    normalised, transform = normalise(vertices)
    return Character(
        vertices=normalised, faces=faces, name=name, transform=transform,
        parts=parts_from_weights(weights, QUADRUPED_JOINT_NAMES, QUADRUPED_BONE_TO_PART, QUADRUPED_PART_NAMES),
        skin_weights=np.asarray(weights, np.float32), joints=transform.to_normalised(joints).astype(np.float32),
        joint_names=list(QUADRUPED_JOINT_NAMES), joint_parents=QUADRUPED_PARENTS.copy(), meta=meta,
    )


def skin_weights(points: np.ndarray, caps: list, n_joints: int, k: float, keep: int = 4) -> np.ndarray:
    """Per point (n, J): the softmax of minus the capsule distances (the smooth minimum's own
    weights) summed per bone; the ``keep`` largest kept, traces under 0.1% dropped, renormalised."""
    d = capsule_distances(points, caps)
    share = np.exp(-(d - d.min(1, keepdims=True)) / k)
    per_bone = np.zeros((len(points), n_joints))
    for c, cap in enumerate(caps):
        per_bone[:, cap.bone] += share[:, c]
    per_bone /= per_bone.sum(1, keepdims=True)
    top = np.argsort(-per_bone, axis=1)[:, :keep]
    kept = np.zeros_like(per_bone)
    np.put_along_axis(kept, top, np.take_along_axis(per_bone, top, axis=1), axis=1)
    kept[kept < 1e-3] = 0.0  # the largest always stays: it is at least 1 / J
    return (kept / kept.sum(1, keepdims=True)).astype(np.float32)
