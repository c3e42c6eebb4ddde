"""Hand the artist a rig: the character as a skinned glTF, with clips as skeletal animation.

The pose field already is a rig. It moves every vertex by blending the rigid motions of our
skeleton's joints, found on the character's own surface, with per-vertex skinning weights
(:meth:`zpt_lib.pose.build_pose_field`'s ``skin``), plus a small residual. A rig keeps the first
part and drops the residual (plain linear blend skinning, what Blender, Godot, Unity and three.js
play):

* **joints** at the positions M finds on the character, at rest, parented as our skeleton;
* **weights**: M's skinning weights, tuned by test-time training over a few poses (the mean of the
  per-pose tuned weights), the 4 largest per vertex renormalised (the glTF ``JOINTS_0`` /
  ``WEIGHTS_0`` limit every engine reads);
* **rigid pieces**: a separate piece of the mesh (a hat, a sword, an armour plate) that the parts
  put in one part moves rigidly with the joint that carries most of it, so it does not bend;
* **clips**: each frame's pose code decoded by the prior into our joints' local rotations, written
  as per-joint rotation channels (not morph targets), so the clip can be edited and retargeted.

The rig is written in the file's units with y up (glTF's convention; a Z-up input is turned).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from zpt_lib.geometry import mesh_pieces

#: Joints per vertex in the exported file by default (glTF's JOINTS_0 / WEIGHTS_0, which every engine
#: reads); :data:`JOINTS_PER_VERTEX_CHOICES` 8 adds a second set (JOINTS_1 / WEIGHTS_1) for tools
#: that read it (Babylon.js); three.js, Godot and Unity's common importers use the first set alone.
MAX_INFLUENCES = 4
JOINTS_PER_VERTEX_CHOICES = (4, 8)


@dataclass
class Rig:
    """A skinned character: in the normalised frame as :func:`character_rig` makes it, in the export
    frame (file units, y up) after :func:`in_export_frame`; what ``save_rigged_glb`` writes."""

    vertices: np.ndarray  # (N, 3) rest
    faces: np.ndarray  # (F, 3)
    joints: np.ndarray  # (J, 3) rest joint positions
    parents: np.ndarray  # (J,) parent index, -1 for the root
    names: list  # (J,) bone names in the chosen convention
    weights: np.ndarray  # (N, J) at most 4 (or 8) non-zero per row, rows sum to 1
    clips: dict = field(default_factory=dict)  # clip name -> local rotations (T, J, 3, 3)
    fps: float = 30.0

    def pose(self, rotations) -> np.ndarray:
        """The rest mesh posed (T, N, 3) by local joint rotations (T, J, 3, 3), plain LBS."""
        import torch

        from zpt_lib.skeleton import lbs

        rotations = torch.as_tensor(np.asarray(rotations, np.float32)).reshape(-1, len(self.joints), 3, 3)
        verts, _ = lbs(torch.as_tensor(self.vertices), torch.as_tensor(self.weights, dtype=torch.float32),
                       rotations, self.joints.astype(np.float32), self.parents)
        return verts.numpy()


def exercise_poses(prior, category: str = "human") -> np.ndarray:
    """Pose codes (10, latent) that between them move every joint: one frame of each generated
    motion (walk, run, jump, wave, reach, squat, kick, sit, bow, dance; the animals' gaits),
    from the validation clips, so no test clip is read."""
    import importlib

    from data_gen.poses import euler_to_rotmat
    from zpt_lib.prior import encode

    P = importlib.import_module("data_gen.poses" if category == "human" else "data_gen.quadruped_poses")
    seed = P.clip_seeds("validation", 1)[0]
    frames = [P.make_clip(motion, seed) for motion in P.MOTIONS]
    rotations = np.stack([euler_to_rotmat(c.euler[c.n_frames // 4]).numpy() for c in frames]).astype(np.float32)
    return encode(prior, rotations)


def character_rig(models, subject, parts, tuning_codes=None, ttt_config=None, names: str = "cmu",
                  influences: str | None = None, joints_per_vertex: int = MAX_INFLUENCES) -> Rig:
    """The rig of a character as M sees it (a :class:`zpt_lib.ttt.Subject`, its predicted ``parts``),
    in the normalised frame, without clips: M's joints; its weights, tuned by test-time training on
    ``tuning_codes`` when given, rigid pieces bound to one joint, ``joints_per_vertex`` (4 or 8) per
    vertex (``influences``, None: :data:`INFLUENCES`; "fitted" refits them over the tuning poses, or the
    exercise poses without them)."""
    import torch

    from zpt_lib.ttt import TTTConfig

    influences = influences or INFLUENCES
    if influences not in INFLUENCE_CHOICES:
        raise ValueError(f"influences must be one of {INFLUENCE_CHOICES}, got {influences!r}")
    if joints_per_vertex not in JOINTS_PER_VERTEX_CHOICES:
        raise ValueError(f"joints_per_vertex must be one of {JOINTS_PER_VERTEX_CHOICES}, got {joints_per_vertex!r}")
    ttt_config = ttt_config or TTTConfig.for_category(models.category)
    weights = skinning_weights(models.field, subject, models.driving_body, tuning_codes, ttt_config)
    weights, _ = bind_rigid_pieces(weights, mesh_pieces(subject.vertices, subject.faces), parts)
    prior = models.prior
    joints, parents = subject.joints[0].numpy(), np.asarray(prior.config.parents)
    if influences == "fitted":
        codes = exercise_poses(prior, models.category) if tuning_codes is None else tuning_codes
        with torch.no_grad():
            rotations = prior.decode(torch.as_tensor(np.asarray(codes, np.float32))).numpy()
        kept = fitted_influences(weights, subject.vertices, joints, parents, rotations, k=joints_per_vertex)
    else:
        kept = keep_largest(weights, joints_per_vertex)
    return Rig(subject.vertices, subject.faces, joints, parents, bone_names(prior.config.joint_names, names), kept)


def skinning_weights(field, subject, driving_body=None, pose_codes=None, ttt_config=None) -> np.ndarray:
    """M's skinning weights (N, J) on a character (a :class:`zpt_lib.ttt.Subject`; mixed with the
    weights carried over from its fitted body where it has them); with
    ``pose_codes`` and a driving body, tuned by test-time training on those poses and averaged."""
    import torch

    from zpt_lib.ttt import TTTConfig, carried_mix, fine_tune, with_carried

    params, B = None, 1
    if pose_codes is not None:
        params, _ = fine_tune(field, subject, driving_body, pose_codes, ttt_config or TTTConfig())
        B = len(pose_codes)
    weights = np.zeros((len(subject.vertices), field.prior.n_joints), np.float64)
    chunk = 20000
    with torch.no_grad():
        for a in range(0, len(subject.vertices), chunk):
            feats = subject.features[a:a + chunk][None].expand(B, -1, -1)
            w = with_carried(torch.softmax(field.head("W", feats, params), dim=-1),
                             carried_mix(subject, slice(a, a + chunk)), params)
            weights[a:a + chunk] = w.mean(0).double().numpy()
    return weights


def rigid_pieces(pieces, parts, min_share: float = 0.9) -> list:
    """The pieces (ids in ``pieces``, one per vertex) to bind rigidly: every piece but the largest (the
    body) whose vertices the parts put, at least ``min_share`` of them, in one part."""
    sizes, parts = np.bincount(pieces), np.asarray(parts)
    body = np.argmax(sizes)
    return [int(piece) for piece in np.flatnonzero(sizes) if piece != body
            and np.bincount(parts[pieces == piece]).max() / sizes[piece] >= min_share]


def bind_rigid_pieces(weights, pieces, parts, min_share: float = 0.9) -> tuple[np.ndarray, int]:
    """Bind each of the :func:`rigid_pieces` rigidly to its main joint (the one carrying most of its
    weight). Returns (weights, number of pieces bound)."""
    weights = np.array(weights, np.float64, copy=True)
    bound = rigid_pieces(pieces, parts, min_share)
    for piece in bound:
        members = np.flatnonzero(pieces == piece)
        joint = int(np.argmax(weights[members].sum(0)))
        weights[members] = 0.0
        weights[members, joint] = 1.0
    return weights, len(bound)


def keep_largest(weights, k: int = MAX_INFLUENCES) -> np.ndarray:
    """The ``k`` largest weights of every row, renormalised to sum to 1 (the rest set to 0)."""
    weights = np.asarray(weights, np.float64)
    k = min(k, weights.shape[1])
    top = np.argpartition(-weights, k - 1, axis=1)[:, :k]
    out = np.zeros_like(weights)
    rows = np.arange(len(weights))[:, None]
    out[rows, top] = weights[rows, top]
    return (out / out.sum(1, keepdims=True)).astype(np.float32)


#: How each vertex's 4 weights are chosen when the rig is tuned on poses (:func:`character_rig`):
#: "cut" keeps the 4 largest, renormalised (:func:`keep_largest`); "fitted" keeps the same 4 joints
#: and chooses their weights so that plain LBS moves the vertex over those poses as all its weights
#: do (:func:`fitted_influences`). Measured on the validation pools (``benchmarks/rig_influences.py
#: --posed``, session 31): the refit brings the rig 30% closer to the one with every weight kept (real
#: validation characters 0.23 -> 0.16 PMD units), but no closer to GT: PMD +0.018 [-0.000, +0.036] on the
#: two real ones (every weight kept is farther still, 3.45 against the cut's 3.39), the generated
#: pools within +-0.001, ELS no measurable difference. The cut stays.
INFLUENCE_CHOICES = ("cut", "fitted")
INFLUENCES = "cut"


def fitted_influences(weights, vertices, joints, parents, rotations, k: int = MAX_INFLUENCES,
                      ridge: float = 1e-3, chunk: int = 20000) -> np.ndarray:
    """The ``k`` largest weights' joints of every row of ``weights`` (N, J), with their weights
    refitted: over the poses ``rotations`` (P, J, 3, 3, local), plain LBS with the k joints alone
    moves the vertex as close (least squares) as all of its weights move it, the k weights summing
    to 1 and none negative. Cutting a vertex's smallest weights and renormalising moves it towards
    its largest joints in every pose; refitting shares what was cut among the joints kept so that
    the blend of their motions stays where it was. ``ridge``: a pull towards the renormalised cut,
    relative to the vertex's own scale, that only decides between joints the poses move alike (an
    unexercised finger's). Rows that the cut leaves whole (a rigid piece) are kept as they are."""
    import torch

    from zpt_lib.skeleton import forward_kinematics

    weights = np.asarray(weights, np.float64)
    cut = keep_largest(weights, k).astype(np.float64)
    out = cut.copy()
    whole = weights.sum(1) - np.where(cut > 0, weights, 0.0).sum(1) <= 1e-6
    rotations = torch.as_tensor(np.asarray(rotations, np.float64)).reshape(-1, len(joints), 3, 3)
    _, transforms = forward_kinematics(rotations, torch.as_tensor(np.asarray(joints, np.float64)), parents)
    rows = np.flatnonzero(~whole)
    for a in range(0, len(rows), chunk):
        part = rows[a:a + chunk]
        out[part] = _refitted(weights[part], cut[part], np.asarray(vertices, np.float64)[part], transforms, k, ridge)
    return out.astype(np.float32)


def _refitted(weights, cut, vertices, transforms, k: int, ridge: float) -> np.ndarray:
    """:func:`fitted_influences` for some rows: ``weights`` and their ``cut`` (n, J), ``vertices``
    (n, 3), the poses' skinning ``transforms`` (P, J, 4, 4)."""
    import torch

    from zpt_lib.skeleton import skin

    kept = np.argsort(-cut, axis=1)[:, :k]  # the kept joints, largest first
    start = np.take_along_axis(cut, kept, 1)
    v = torch.as_tensor(vertices)
    target = skin(v, torch.as_tensor(weights), transforms).numpy()  # (P, n, 3): where all weights put it
    carried = transforms[:, torch.as_tensor(kept)]  # (P, n, k, 4, 4)
    moved = (carried[..., :3, :3] @ v[None, :, None, :, None]).squeeze(-1) + carried[..., :3, 3]  # (P, n, k, 3)
    A = np.transpose(moved.numpy(), (1, 0, 3, 2)).reshape(len(v), -1, k)  # (n, 3P, k): each kept joint's motion
    b = np.transpose(target, (1, 0, 2)).reshape(len(v), -1)  # (n, 3P)
    H = A.transpose(0, 2, 1) @ A
    pull = ridge * np.trace(H, axis1=1, axis2=2)[:, None, None] / k * np.eye(k)
    c = (A.transpose(0, 2, 1) @ b[..., None])[..., 0] + (pull @ start[..., None])[..., 0]
    active = start > 0
    for _ in range(k):  # a joint whose weight comes out negative is dropped and the rest refitted
        w = _sum_to_one_solution(H + pull, c, active)
        negative = active & (w < 0)
        if not negative.any():
            break
        active &= ~negative
    w = np.clip(w, 0.0, None)
    fitted = np.zeros_like(weights)
    np.put_along_axis(fitted, kept, w / w.sum(1, keepdims=True), 1)
    return fitted


def _sum_to_one_solution(H, c, active) -> np.ndarray:
    """Per row, ``w`` (n, k) minimising ``w'Hw/2 - c'w`` with ``sum(w) = 1`` and ``w = 0`` where not
    ``active`` (the inactive rows and columns of H replaced by the identity's)."""
    m = active.astype(np.float64)
    Hm = H * m[:, :, None] * m[:, None, :] + np.eye(H.shape[1]) * (1 - m)[:, :, None]
    y = np.linalg.solve(Hm, (c * m)[..., None])[..., 0]
    z = np.linalg.solve(Hm, m[..., None])[..., 0]
    mu = ((y * m).sum(1) - 1.0) / np.maximum((z * m).sum(1), 1e-12)
    return (y - mu[:, None] * z) * m


def bone_names(joint_names, convention: str = "cmu") -> list:
    """Our joint names ("cmu": Anny's CMU-style names) or Mixamo's (``mixamorig:Hips``, ...); joints
    Mixamo has no bone for keep ours."""
    if convention == "cmu":
        return list(joint_names)
    if convention != "mixamo":
        raise ValueError(f"bone names: choose 'cmu' or 'mixamo', got {convention!r}")
    from zpt_lib.retarget import JOINT_NAME_TABLES

    ours_to_mixamo = {ours: f"mixamorig:{theirs}" for theirs, ours in JOINT_NAME_TABLES["mixamo"].items()}
    return [ours_to_mixamo.get(n, n) for n in joint_names]


def in_export_frame(rig: Rig, character) -> Rig:
    """A normalised-frame rig moved to the export frame: the file's units and position, turned y up.
    Only a scale and a shift away from the normalised frame, so joint rotations carry over."""
    t = character.transform

    def move(points):
        return (np.asarray(points, np.float64) / t.scale + np.asarray(t.rotation) @ np.asarray(t.offset)).astype(np.float32)

    return Rig(move(rig.vertices), rig.faces, move(rig.joints), rig.parents, rig.names, rig.weights, rig.clips, rig.fps)


def _unit_quaternions(rotations) -> np.ndarray:
    """(T, J, 4) x, y, z, w quaternions of (T, J, 3, 3), signs chosen so that consecutive frames
    interpolate the short way."""
    import roma
    import torch

    q = roma.rotmat_to_unitquat(torch.as_tensor(np.asarray(rotations, np.float64))).numpy()
    for t in range(1, len(q)):
        flip = (q[t] * q[t - 1]).sum(-1) < 0
        q[t, flip] *= -1
    return q.astype(np.float32)


def save_rigged_glb(path, rig: Rig) -> Path:
    """Write ``rig`` as one binary glTF: a skinned mesh, its joint nodes and inverse bind matrices,
    and every clip as a rotation channel per joint (LINEAR keys at ``rig.fps``). Up to 4 joints a
    vertex go in JOINTS_0 / WEIGHTS_0, up to 8 in JOINTS_1 / WEIGHTS_1 too; a rig with more on some
    vertex is refused (cut it with :func:`keep_largest`). Atomic."""
    import pygltflib as g
    import trimesh

    from zpt_lib.character import validate_mesh
    from zpt_lib.io import GlbBuffers

    path = Path(path)
    vertices, faces = validate_mesh(rig.vertices, rig.faces, str(path))
    J = len(rig.joints)
    glb = GlbBuffers()
    add = glb.add

    # 4 influences a vertex (JOINTS_0 / WEIGHTS_0), or 8 when some vertex has more (JOINTS_1 / WEIGHTS_1 too)
    most = int((rig.weights > 0).sum(1).max())
    if most > max(JOINTS_PER_VERTEX_CHOICES):
        raise ValueError(f"{path}: the rig has up to {most} joints on a vertex; "
                         f"at most {max(JOINTS_PER_VERTEX_CHOICES)} can be written (keep_largest)")
    width = MAX_INFLUENCES * max(1, -(-most // MAX_INFLUENCES))
    order = np.argsort(-rig.weights, axis=1)[:, :width]
    influence = np.take_along_axis(rig.weights, order, axis=1).astype(np.float32)
    influence /= influence.sum(1, keepdims=True)
    order[influence == 0] = 0  # unused slots: joint 0 with weight 0
    normals = trimesh.Trimesh(vertices, faces, process=False).vertex_normals.astype(np.float32)
    # a vertex no face uses (or only degenerate ones) has no normal; glTF wants unit length everywhere
    normals[np.linalg.norm(normals, axis=1) < 0.5] = (0.0, 1.0, 0.0)
    attributes = g.Attributes(
        POSITION=add(vertices, g.VEC3, g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        NORMAL=add(normals, g.VEC3, g.FLOAT, g.ARRAY_BUFFER))
    for k in range(width // MAX_INFLUENCES):  # pygltflib writes JOINTS_1 / WEIGHTS_1 as set here
        block = slice(MAX_INFLUENCES * k, MAX_INFLUENCES * (k + 1))
        setattr(attributes, f"JOINTS_{k}", add(np.ascontiguousarray(order[:, block].astype(np.uint16)), g.VEC4,
                                               g.UNSIGNED_SHORT, g.ARRAY_BUFFER))
        setattr(attributes, f"WEIGHTS_{k}", add(np.ascontiguousarray(influence[:, block]), g.VEC4, g.FLOAT,
                                                g.ARRAY_BUFFER))
    indices = add(faces.astype(np.uint32).ravel(), g.SCALAR, g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    # inverse bind matrices: each joint's rest transform is a translation to it (column-major)
    ibm = np.tile(np.eye(4, dtype=np.float32), (J, 1, 1))
    ibm[:, :3, 3] = -rig.joints
    inverse_binds = add(np.ascontiguousarray(np.transpose(ibm, (0, 2, 1))), g.MAT4, g.FLOAT)

    first_joint = 1  # node 0 is the mesh
    nodes = [g.Node(name=path.stem, mesh=0, skin=0)]
    for j in range(J):
        p = rig.parents[j]
        local = rig.joints[j] - (rig.joints[p] if p >= 0 else 0.0)
        children = [first_joint + int(c) for c in np.flatnonzero(np.asarray(rig.parents) == j)]
        nodes.append(g.Node(name=rig.names[j], translation=[float(v) for v in local], children=children or None))
    roots = [first_joint + j for j in range(J) if int(rig.parents[j]) < 0]
    animations = []
    for name, rotations in rig.clips.items():
        rotations = np.asarray(rotations).reshape(-1, J, 3, 3)
        times = add((np.arange(len(rotations)) / rig.fps).astype(np.float32), g.SCALAR, g.FLOAT, minmax=True)
        quats = _unit_quaternions(rotations)
        samplers, channels = [], []
        for j in range(J):
            samplers.append(g.AnimationSampler(input=times, output=add(quats[:, j], g.VEC4, g.FLOAT),
                                               interpolation="LINEAR"))
            channels.append(g.AnimationChannel(sampler=j, target=g.AnimationChannelTarget(node=first_joint + j,
                                                                                          path="rotation")))
        animations.append(g.Animation(name=name, samplers=samplers, channels=channels))
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="zpt_lib.rig_export (ZPT Workbook)"),
        scene=0, scenes=[g.Scene(nodes=[0, *roots])], nodes=nodes,
        meshes=[g.Mesh(name=path.stem, primitives=[g.Primitive(attributes=attributes, indices=indices)])],
        skins=[g.Skin(name="armature", joints=list(range(first_joint, first_joint + J)),
                      inverseBindMatrices=inverse_binds, skeleton=roots[0])],
        animations=animations or None, accessors=glb.accessors, bufferViews=glb.views)
    return glb.save(gltf, path)
