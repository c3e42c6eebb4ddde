"""The character's joints, fitted on its own surface (beyond the paper).

The pose field finds each joint as an attention-weighted mean of the character's surface points
(:meth:`zpt_lib.nets.PoseField.joints`). On bodies like its training bodies that is accurate (about
2% of the height off), but on a real character it can be far off: on the developer set's witch,
read through her wide hat and skirt, the joints are 19% of her height off on average and an upper
arm 50%; with her own rig's joints in their place, the same field's PMD falls from 22.6 to 2.8
(``benchmarks/joint_fit.py``). So the joints are fitted again, on the surface:

1. the rest estimate (:func:`zpt_lib.rest.estimate_rest`) has already posed the driving body
   (the rigged body test-time training ships with) by a pose code, stretched per axis and shifted,
   to cover the mesh, from a few starts;
2. :func:`fit_joints` goes on from the start that fits best, the body held at the rest the
   estimate reads, and now re-proportions it: every segment (a joint and what it carries) gets a
   length and a thickness scale, mirrored left and right; each segment's child joints move with it,
   so the skeleton stays connected;
3. beside the chamfer distance to the mesh, a robust term holds the body's joints near those the
   field found (Geman-McClure: a joint the field put within ``sigma`` is held there, one far off
   is let go), so the field's joints stay where the surface does not argue, and are moved where
   they are far from any body that covers the mesh.

The fitted body's joints, at the rest it was posed in, are the character's joints: what the pose
field, test-time training and the exported rig then use (:func:`zpt_lib.pipeline.prepare`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

#: Adam steps of the joint fit, after the rest estimate's; its samples, learning rate and the
#: weights of its terms: how far the pose code may move from the estimate's (``pose="free"`` only),
#: how far the segments may be re-proportioned (squared log scales), and the hold on the field's
#: joints with its scale (normalised units: the character is 1 tall). ``pose``: "estimate" keeps the
#: body at the rest the estimate reads (:func:`read_rest_rotations`), "free" lets its pose code move too.
#: Chosen on the validation pools by the rule written before the runs (``benchmarks/joint_fit.py``):
#: round 1 (``joint_fit_round1.json``) let the pose move, and no setting passed: on one stylized
#: character the estimate's raw code had folded arms that its reading had put back, and the fit put
#: the hands 0.24-0.34 off. Round 2 (``joint_fit_round2.json``) holds the read rest; with the hold 3.0
#: every pool's PMD is lower (game-like -0.17 [-0.25, -0.11], lower on 12 of 12; stylized -0.11
#: [-0.17, -0.05]; clothed -0.02 [-0.04, -0.01]; the two real characters 12.54 -> 3.41). Read once
#: on the test suites afterwards (``eval_compare_session24.json``, with TTT): stylized -0.10 [-0.15,
#: -0.05]; clothed and game-like no measurable difference; the real humanoids no measurable difference
#: (+1.16 [-1.30, +4.24]), lower on 8 of 11 and much worse on three (an armless walker, a rest misread).
#: Round 3 (session 26, after TTT, with the A-posed real pool; ``joint_fit_round3.json``): ``sigma`` 0.03
#: is better on both real pools but not admissible (one game-like character 6.03 -> 10.56), and
#: ``w_proportion`` 1e-4 no better: these settings stay. Round 4 (session 31, ``joint_fit_steps.json``, for
#: the cold start): 50 or 30 steps are not as good as 100 within 1% on every pool (the game-like and
#: clothed pools' intervals past it), though better on the real ones.
JOINT_FIT = {"steps": 100, "points": 2000, "lr": 0.03, "w_code": 1e-4, "w_proportion": 1e-3,
             "w_field": 3.0, "sigma": 0.05, "pose": "estimate"}


#: How the skin weights carried over from the fitted body are mixed with the field's
#: (:func:`carried_share`: ``share`` everywhere, or a full share within about ``reach`` of the body),
#: when ``prepare(..., weights="carried")`` asks for them (not the default). Chosen on the validation
#: pools by the rule written before the runs (``benchmarks/skin_weights.py``). Rounds 1-2, without TTT,
#: chose reach 0.08 (the two real characters 3.42 -> 2.68); read on the test suites with TTT
#: (``eval_carried_weights.json``) it cost the real humanoids' surface, ELS 0.943 -> 0.794 (-0.158
#: [-0.258, -0.070]), with PMD no measurably different: TTT tunes the field's weights, and where the
#: carried share is full there is nothing left for it to tune. Round 3 (``skin_weights_round3.json``)
#: posed every variant after TTT and judged ELS too: only a share of 0.25 everywhere passes (real 3.55
#: -> 3.32, lower on both; stylized -0.05 [-0.11, -0.01]; clothed -0.03 [-0.06, -0.02]; game-like
#: +0.03 [+0.01, +0.05], inside the margin; ELS no lower anywhere but game-like, -0.006). Read on the
#: test suites (``eval_carried_quarter.json``, session 26) it too cost the real humanoids' surface, ELS
#: 0.943 -> 0.899 (-0.052 [-0.109, -0.015], lower on 10 of 11), PMD no measurably different (-0.60
#: [-1.46, +0.21]): the two real validation characters did not foresee the eleven, so it stays an option.
CARRIED_WEIGHTS = {"share": 0.25, "reach": None}

#: How much of each vertex's skin weights bone heat's make (:func:`heat_weights`, mixed with the
#: field's by :func:`zpt_lib.ttt.with_carried`) when ``prepare(..., weights="heat")`` asks for them.
#: Chosen on the validation pools by round 3's rule with TTT (``benchmarks/skin_weights.py --heat``, round 4,
#: ``skin_weights_round4.json``): a quarter share is admissible (the two real characters -0.25 [-0.48,
#: -0.01], lower on both; clothed -0.02 [-0.04, -0.00]; game-like +0.05 [+0.02, +0.09], inside the
#: margin; ELS no lower but game-like's -0.003); bone heat alone costs the game-like pool (+0.39).
#: Read on the test suites as the gate for a default (session 29, ``eval_heat_quarter.json``,
#: ``eval_compare_session29.json``): the real humanoids' PMD no measurably different (15.15 -> 14.64,
#: -0.48 [-1.32, +0.37], lower on 8 of 11), their ELS measurably lower (0.943 -> 0.934, -0.009 [-0.014,
#: -0.003]); clothed -0.02 [-0.02, -0.01]; stylized and game-like no measurable difference. An option.
#: Round 5 (session 30, ``skin_weights_round5.json``, the same rule) chose the quarter share with the
#: visibility test (``visible``, :func:`visible_bones`) and the share tuned by TTT beside M's heads
#: (``zpt_lib.ttt.TTTConfig.share_lr``, 0.05): mean over the
#: pools 2.888 against round 4's 2.952; the two real characters -0.51 [-1.00, -0.01], lower on both;
#: game-like no measurable difference (+0.02 [-0.01, +0.05]: TTT lowers the share there). Its gate on
#: the test suites (``eval_heat_tuned.json``, ``eval_compare_session30_*.json``): the real humanoids' PMD
#: and ELS no measurably different (-0.22 [-1.66, +1.28]; +0.001 [-0.004, +0.007]), but the exported
#: rig's real ELS measurably lower (-0.008 [-0.015, -0.003]) and ours' on the game-like suite (-0.0008
#: [-0.0013, -0.0003]): still an option.
HEAT_WEIGHTS = {"share": 0.25, "visible": True}


@dataclass(frozen=True)
class JointFit:
    """The joints (J, 3) fitted on a character (normalised frame, at its rest), the fit's final
    chamfer distance, each joint's segment length and thickness scales (J,), and the fitted body's
    vertices (the driving body's, in its order, re-proportioned and posed over the mesh)."""

    joints: np.ndarray
    chamfer: float
    lengths: np.ndarray
    thicknesses: np.ndarray
    body_vertices: np.ndarray


def robust_hold(distances, sigma: float):
    """The Geman-McClure penalty of ``distances`` (numpy or torch) in units of ``sigma``:
    ``r^2 / (1 + r^2)`` with ``r = d / sigma``. Near 0 it grows as ``r^2`` (a spring back to the
    field's joint); far off it flattens out at 1, so a joint the surface pulls far away costs at
    most a constant and is let go."""
    r2 = (distances / sigma) ** 2
    return r2 / (1 + r2)


def mirrored(name: str) -> str:
    """The joint on the other side (LeftArm <-> RightArm, LHipJoint <-> RHipJoint); else the same."""
    for a, b in (("Left", "Right"), ("LHip", "RHip"), ("LThumb", "RThumb")):
        for this, other in ((a, b), (b, a)):
            if name.startswith(this):
                return other + name[len(this):]
    return name


def segment_directions(joints: np.ndarray, names, parents) -> np.ndarray:
    """The unit direction (J, 3) of each joint's segment at rest: towards its primary child (the
    spine for the hips), its first child, or on from its parent for an end joint."""
    from zpt_lib.retarget import skeleton_for

    primary, index = skeleton_for(list(names)).primary_child, {n: i for i, n in enumerate(names)}
    out = np.zeros_like(joints, dtype=np.float64)
    for j, name in enumerate(names):
        children = [c for c, p in enumerate(parents) if p == j]
        if name in primary:
            v = joints[index[primary[name]]] - joints[j]
        elif children:
            v = joints[children[0]] - joints[j]
        else:
            v = joints[j] - joints[parents[j]]
        if np.linalg.norm(v) < 1e-6 and parents[j] >= 0:  # the joint lies on its child: on from its parent
            v = joints[j] - joints[parents[j]]
        out[j] = v / np.linalg.norm(v) if np.linalg.norm(v) >= 1e-6 else (0.0, 1.0, 0.0)
    return out


def reproportioned(points, weights, joints, parents, directions, lengths, thicknesses):
    """The body at rest with each segment scaled about its joint: ``lengths`` along its direction
    and ``thicknesses`` across it ((S, J) each, torch). Returns ``(points (S, n, 3), joints (S, J, 3))``:
    a child joint moves with its parent's segment, a point with its skinning weights' segments."""
    import torch

    outer = directions[:, :, None] * directions[:, None, :]  # (J, 3, 3)
    scale = (thicknesses[..., None, None] * torch.eye(3) + (lengths - thicknesses)[..., None, None] * outer)
    moved = [joints[0].expand(len(lengths), 3)]
    for c in range(1, len(parents)):  # parents first
        p = parents[c]
        moved.append(moved[p] + scale[:, p] @ (joints[c] - joints[p]))
    moved = torch.stack(moved, 1)  # (S, J, 3)
    per_segment = (moved[:, None] + torch.einsum("sjab,nb->snja", scale, points)
                   - torch.einsum("sjab,jb->sja", scale, joints)[:, None])  # (S, n, J, 3)
    return (weights[None, :, :, None] * per_segment).sum(2), moved


def read_rest_rotations(prior, estimate) -> np.ndarray:
    """Our skeleton's local rotations (J, 3, 3) of the rest an estimate reads
    (:func:`zpt_lib.rest.rest_world_rotations` of its bones, made local to each parent)."""
    from zpt_lib.rest import rest_world_rotations

    world = rest_world_rotations(prior, estimate.bones, estimate.directions, estimate.t_pose_degrees)
    return np.stack([world[j] if p < 0 else world[p].T @ world[j] for j, p in enumerate(prior.config.parents)])


def fit_joints(vertices, faces, driving_body, prior, estimate, field_joints, seed: int = 0, cache: bool = True,
               **changes) -> JointFit:
    """Fit the joints of a mesh (normalised frame) from a rest estimate (:class:`zpt_lib.rest.RestEstimate`
    of the same mesh and body) and the joints the field found on it (J, 3): see the module's text.
    ``changes``: settings other than :data:`JOINT_FIT`. Deterministic; cached on disk by mesh, body,
    estimate, field joints and settings (``.cache/joint_fits``)."""
    from zpt_lib.config import cache_dir
    from zpt_lib.shape import mesh_hash, model_hash

    unknown = set(changes) - set(JOINT_FIT)
    if unknown:
        raise ValueError(f"unknown joint-fit settings {sorted(unknown)}; the settings are {sorted(JOINT_FIT)}")
    settings = {**JOINT_FIT, **changes}
    if settings["pose"] not in ("estimate", "free"):
        raise ValueError(f"pose must be 'estimate' or 'free', got {settings['pose']!r}")
    field_joints = np.asarray(field_joints, np.float32).reshape(-1, 3)
    body_hash = mesh_hash(driving_body.vertices, driving_body.faces)
    key = ("with the body", sorted(settings.items()), seed, body_hash, model_hash(prior))
    digest = hashlib.sha1(repr(key).encode())
    for array in (estimate.starts[k] for k in sorted(estimate.starts)):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(np.ascontiguousarray(estimate.directions, np.float64).tobytes())  # the rest the body is posed in (a told one)
    digest.update(field_joints.tobytes())
    path = cache_dir("joint_fits") / f"{mesh_hash(vertices, faces)}-{digest.hexdigest()[:16]}.npz"
    if cache and path.is_file():
        with np.load(path) as z:
            return JointFit(z["joints"], float(z["chamfer"]), z["lengths"], z["thicknesses"], z["body_vertices"])
    fitted = _fit(vertices, faces, driving_body, prior, estimate, field_joints, seed, **settings)
    if cache:
        from zpt_lib.io import atomic_path

        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, joints=fitted.joints, chamfer=fitted.chamfer, lengths=fitted.lengths,
                         thicknesses=fitted.thicknesses, body_vertices=fitted.body_vertices)
    return fitted


def _fit(vertices, faces, body, prior, estimate, field_joints, seed, steps, points, lr, w_code, w_proportion,
         w_field, sigma, pose) -> JointFit:
    import torch

    from zpt_lib.rest import fit_samples, symmetric_chamfer
    from zpt_lib.skeleton import forward_kinematics, skin

    target, target_tree, body_points, weights = fit_samples(vertices, faces, body, points, seed)
    names, parents = prior.config.joint_names, [int(p) for p in body.rig_parents]
    rest_joints = torch.as_tensor(np.asarray(body.rig_joints), dtype=torch.float32)
    directions = torch.as_tensor(segment_directions(np.asarray(body.rig_joints), names, parents), dtype=torch.float32)
    sides = sorted({min(n, mirrored(n)) for n in names})  # one scale for a joint and its mirror
    side_of = torch.as_tensor([sides.index(min(n, mirrored(n))) for n in names])
    held = torch.as_tensor(field_joints)

    def field_term(joints):  # each joint held near the field's, let go where far off
        return w_field * sigma * robust_hold((joints - held).norm(dim=-1), sigma).mean(-1)

    rest = torch.as_tensor(read_rest_rotations(prior, estimate), dtype=torch.float32)[None]

    def fitted_body(code, log_scale, shift, log_length, log_thickness, body_points=body_points, weights=weights):
        points, joints = reproportioned(body_points, weights, rest_joints, parents, directions,
                                        log_length[:, side_of].exp(), log_thickness[:, side_of].exp())
        rotations = prior.decode(code) if pose == "free" else rest.expand(len(code), -1, -1, -1)
        posed_joints, transforms = forward_kinematics(rotations, joints, parents)
        posed = skin(points, weights, transforms)  # each start's own re-proportioned rest
        return posed * log_scale[:, None].exp() + shift[:, None], posed_joints * log_scale[:, None].exp() + shift[:, None]

    starts = {k: torch.as_tensor(v) for k, v in estimate.starts.items()}
    with torch.no_grad():  # each start's joints as the estimate left it: which start to go on from
        zero = torch.zeros(len(starts["codes"]), len(sides))
        _, joints = fitted_body(starts["codes"], starts["log_scales"], starts["shifts"], zero, zero)
        first = int((starts["chamfers"] + field_term(joints)).argmin())
    start_code = starts["codes"][first:first + 1]
    params = [start_code.clone(), starts["log_scales"][first:first + 1].clone(), starts["shifts"][first:first + 1].clone(),
              torch.zeros(1, len(sides)), torch.zeros(1, len(sides))]
    for p in params:
        p.requires_grad_(True)
    optimiser = torch.optim.Adam(params if pose == "free" else params[1:], lr=lr)
    for step in range(steps + 1):
        posed, joints = fitted_body(*params)
        chamfer = symmetric_chamfer(posed[0], target, target_tree)
        if step == steps:
            break
        optimiser.zero_grad()
        (chamfer + field_term(joints)[0] + w_code * (params[0] - start_code).pow(2).sum()
         + w_proportion * (params[3].pow(2).sum() + params[4].pow(2).sum())).backward()
        optimiser.step()
    lengths, thicknesses = (p.detach()[0, side_of].exp().numpy() for p in params[3:])
    with torch.no_grad():  # the whole fitted body, for weights carried over from it (:func:`carried_weights`)
        surface = fitted_body(*params, body_points=torch.as_tensor(np.asarray(body.vertices, np.float32)),
                              weights=torch.as_tensor(np.asarray(body.skin_weights, np.float32)))[0][0]
    return JointFit(joints.detach()[0].numpy().astype(np.float32), float(chamfer.detach()), lengths, thicknesses,
                    surface.numpy().astype(np.float32))


def carried_weights(vertices, body_vertices, body_weights, neighbours: int = 4):
    """Skin weights (N, J) for a mesh's vertices, carried over from a body fitted to it
    (:attr:`JointFit.body_vertices` and the body's weights): each vertex takes the inverse-distance
    mean of its nearest body vertices' weights (so a sleeve takes its arm's, a held sword its hand's).
    Returns ``(weights, distance)``: also each vertex's distance (N,) to the nearest body vertex."""
    from scipy.spatial import cKDTree

    # k as a list: (N, k) arrays even for one neighbour
    distance, index = cKDTree(np.asarray(body_vertices)).query(np.asarray(vertices), k=list(range(1, neighbours + 1)))
    share = 1.0 / np.maximum(distance, 1e-6)
    share /= share.sum(1, keepdims=True)
    weights = np.einsum("nk,nkj->nj", share, np.asarray(body_weights)[index]).astype(np.float32)
    return weights, distance[:, 0].astype(np.float32)


#: Which of a mesh's vertices take their skin weights straight from the fitted body in
#: :func:`inpainted_weights`: within ``distance`` of a body vertex (the character is 1 tall) whose
#: normal is within ``degrees`` of its own. The values of Abdrashitov et al. 2023 ("Robust skin weights
#: transfer via weight inpainting": 5% of the size, 30 degrees), not tuned here.
INPAINT_MATCH = {"distance": 0.05, "degrees": 30.0}


def inpainted_weights(vertices, faces, body_vertices, body_faces, body_weights, distance: float | None = None,
                      degrees: float | None = None):
    """Skin weights (N, J) carried over from a body fitted to a mesh the robust way (Abdrashitov et
    al. 2023): a vertex near a body vertex that faces its way (:data:`INPAINT_MATCH`) takes that body
    vertex's weights; every other vertex's weights are inpainted, the harmonic interpolation of the
    matched ones over the mesh's own edges. So a torso vertex that touches a hanging arm's body is not
    given the arm's weights (the arm's surface there faces the other way) and takes its torso
    neighbours' instead, where :func:`carried_weights` would hand it the arm's. A piece of the mesh
    with no matched vertex keeps :func:`carried_weights`' weights. Returns ``(weights, matched (N,) bool)``."""
    distance = INPAINT_MATCH["distance"] if distance is None else distance
    degrees = INPAINT_MATCH["degrees"] if degrees is None else degrees
    from zpt_lib.geometry import weld

    # on the mesh with the copies of a vertex at one place welded (flat-shaded, UV seams), so that
    # its pieces are what is connected on the surface, and each vertex has one smooth normal
    where, welded_faces, index = weld(vertices, np.asarray(faces))
    weights, matched = _inpainted(where.astype(np.float64), welded_faces, body_vertices, body_faces,
                                  np.asarray(body_weights, np.float64), distance, degrees)
    return weights[index].astype(np.float32), matched[index]


def _inpainted(vertices, faces, body_vertices, body_faces, body_weights, distance, degrees):
    import scipy.sparse as sp
    import trimesh
    from scipy.sparse.csgraph import connected_components
    from scipy.sparse.linalg import spsolve
    from scipy.spatial import cKDTree

    from zpt_lib.metrics import mesh_edges

    normals = trimesh.Trimesh(vertices, faces, process=False).vertex_normals
    body_normals = trimesh.Trimesh(np.asarray(body_vertices, np.float64), body_faces, process=False).vertex_normals
    gap, nearest = cKDTree(np.asarray(body_vertices)).query(vertices)
    matched = (gap < distance) & ((normals * body_normals[nearest]).sum(1) > np.cos(np.radians(degrees)))
    weights, _ = carried_weights(vertices, body_vertices, body_weights)
    weights = weights.astype(np.float64)
    weights[matched] = body_weights[nearest[matched]]
    edges = mesh_edges(faces)
    edges = edges[edges[:, 0] != edges[:, 1]]  # a face's welded corners
    n = len(vertices)
    adjacency = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    adjacency = adjacency + adjacency.T
    _, piece = connected_components(adjacency, directed=False)
    anchored = np.isin(piece, np.unique(piece[matched]))
    inpainted = ~matched & anchored  # pieces with no match keep the carried weights
    free, fixed = np.flatnonzero(inpainted), np.flatnonzero(~inpainted)
    if len(free):
        laplacian = (sp.diags(np.asarray(adjacency.sum(1)).ravel()) - adjacency).tocsr()
        rhs = -laplacian[free][:, fixed] @ weights[fixed]
        solved = spsolve(laplacian[free][:, free].tocsc(), rhs)
        weights[free] = np.clip(np.asarray(solved).reshape(len(free), -1), 0.0, None)
    return weights / np.maximum(weights.sum(1, keepdims=True), 1e-12), matched


def heat_weights(vertices, faces, joints, parents, visible: bool = False, leaves_to_surface: bool = True,
                 pieces_hold_bones: bool = True):
    """Skin weights (N, J) from the character's own surface and skeleton, by bone heat (Baran and
    Popovic 2007, "Automatic rigging and animation of 3D characters"; Blender's automatic weights):
    each joint's weights are the equilibrium of heat diffusing over the (welded) surface, every
    vertex heated by its nearest bone with a strength falling as the inverse square of its distance,
    ``(-L + A H) w_j = A H p_j`` (``L`` the cotangent Laplacian, ``A`` the vertex areas, ``H`` the
    heat, ``p_j`` 1 where bone j is nearest). A joint's bones are the segments to its children; a
    leaf's (a head, a toe) runs on along its parent's direction, with ``leaves_to_surface`` to where
    it leaves the mesh, as Pinocchio's reach the surface (so a tall head's crown is its own bone's,
    not the neck's), else half its parent's length. Weights are smooth over
    the surface and each piece of the mesh (a helmet, a held sword) takes those of the bones nearest
    to it; with ``pieces_hold_bones`` a closed piece that holds some bones but not most (a game
    character's forearm built as a box of its own, a mitten) is heated only by those and by the bones
    no closed piece holds (:func:`held_bones`), so the end of a forearm box that reaches past the
    elbow is not the upper arm's.
    ``visible``: Pinocchio's visibility test (:func:`visible_bones`): a vertex is heated by its
    nearest bone that it *sees* (the segment to the bone stays inside the mesh), so a hand hanging
    against a thigh heats the hand, not the thigh's near side; a vertex that sees none of its nearest
    bones (a loose piece: a hat, a cape's hem) is heated by its nearest, as without the test."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from zpt_lib.geometry import weld

    places, faces, index = weld(vertices, np.asarray(faces))
    places = places.astype(np.float64)
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    joints, n = np.asarray(joints, np.float64), len(places)
    starts, ends, owner = _bones(joints, parents, (places, faces) if leaves_to_surface else None)
    distance = _segment_distances(places, starts, ends)
    if pieces_hold_bones:  # judged on the leaves' short bones: a head's run up into a helmet is the head piece's
        distance = np.where(held_bones(places, faces, *_bones(joints, parents)[:2]), distance, np.inf)
    if visible:
        seen = visible_bones(places, faces, starts, ends, distance)
        distance = np.where(seen | ~seen.any(1, keepdims=True), distance, np.inf)
    heat, per_joint = bone_heat(distance, owner, len(joints))
    laplacian, area = _cotangent_laplacian(places, faces)
    system = (-laplacian + sp.diags(area * heat)).tocsc()
    moved = np.flatnonzero(per_joint.any(0))
    solved = splu(system).solve((area * heat)[:, None] * per_joint[:, moved])
    weights = np.zeros((n, len(joints)))
    weights[:, moved] = np.clip(solved, 0.0, None)
    weights /= np.maximum(weights.sum(1, keepdims=True), 1e-12)
    return weights[index].astype(np.float32)


def bone_anchors(vertices, faces, joints, parents, confidence: float = 0.95, weights=None) -> np.ndarray:
    """(N,) for each vertex the joint whose bone alone carries it, -1 where none does: bone heat's
    weights (:func:`heat_weights`, with the visibility test) of at least ``confidence`` for one joint,
    the middle of a forearm or a shin, a head, a hand, not the flesh around a joint, where how
    the joints share it is the skinning's question. Test-time training's bone term holds these
    vertices to their bone's motion (:attr:`zpt_lib.ttt.TTTConfig.w_bones`). ``weights``: those bone
    heat weights (N, J) when already made (several confidences, one heat)."""
    if weights is None:
        weights = heat_weights(vertices, faces, joints, parents, visible=True)
    weights = np.asarray(weights)
    return np.where(weights.max(1) >= confidence, weights.argmax(1), -1)


def bone_heat(distance, owner, n_joints: int):
    """Bone heat's sources: each vertex is heated by its nearest bone, ``1 / d^2`` for that bone's
    distance ``d`` (floored at 1e-4), and the heat is that bone's joint's. ``distance`` (N, B): each
    vertex's distance to each bone; ``owner`` (B,): the joint each bone belongs to. Returns ``(heat
    (N,), nearest (N, n_joints))``, ``nearest`` 1 on the joint whose bone is nearest (bones equally
    near share it), 0 elsewhere: the ``H`` and ``p_j`` of :func:`heat_weights`."""
    distance = np.asarray(distance, np.float64)
    closest = distance.min(1)
    tied = distance <= closest[:, None] * (1 + 1e-6)
    nearest = np.zeros((len(distance), n_joints))
    np.add.at(nearest.T, np.asarray(owner), (tied / tied.sum(1, keepdims=True)).T)
    return 1.0 / np.maximum(closest, 1e-4) ** 2, nearest


#: The visibility test's settings: how many of a vertex's nearest bones are tested, and where along
#: the segment from the vertex to each bone's nearest point the mesh's inside is checked (shares of it).
VISIBILITY = {"nearest": 4, "along": (0.2, 0.4, 0.6, 0.8)}


def visible_bones(vertices, faces, starts, ends, distance, nearest: int = VISIBILITY["nearest"],
                  along=VISIBILITY["along"]):
    """Which bones (N, B, bool) each vertex sees: of its ``nearest`` bones by ``distance`` (N, B),
    those whose segment from the vertex to the bone's nearest point stays inside the mesh (the
    generalised winding number above 1/2 at each share ``along`` it: well defined on open and
    many-piece meshes). Bones further than the ``nearest`` are not tested and count as unseen."""
    from zpt_lib.geometry import occupancy

    vertices = np.asarray(vertices, np.float64)
    order = np.argsort(distance, axis=1)[:, :nearest]  # (N, K)
    a = starts[order]  # (N, K, 3)
    closest = vertices[:, None] - _from_segment(vertices[:, None] - a, ends[order] - a)
    shares = np.asarray(along, np.float64)[:, None, None, None]
    probes = vertices[None, :, None] + shares * (closest - vertices[:, None])[None]  # (S, N, K, 3)
    inside = occupancy(vertices, faces, probes.reshape(-1, 3)).reshape(probes.shape[:-1]).all(0)
    seen = np.zeros(distance.shape, bool)
    np.put_along_axis(seen, order, inside, axis=1)
    return seen


def _closed(faces) -> bool:
    """Whether a (welded) triangle mesh has no boundary: every edge is shared by two faces or more."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return bool((np.unique(edges, axis=0, return_counts=True)[1] > 1).all())


def _bones(joints, parents, mesh=None):
    """Segments (starts (B, 3), ends (B, 3), the joint each belongs to (B,)): a joint's bones run to
    each of its children; a leaf's runs on along its parent's direction, half its parent's length or,
    given ``mesh`` (vertices, faces), to where that ray leaves the mesh if further (:func:`_reach`)."""
    children = {j: [c for c, p in enumerate(parents) if p == j] for j in range(len(parents))}
    leaves = [j for j, p in enumerate(parents) if p >= 0 and not children[j]]
    reach = dict(zip(leaves, _reach(mesh, joints[leaves], joints[leaves] - joints[[parents[j] for j in leaves]])
                      if mesh is not None and leaves else [0.0] * len(leaves)))
    starts, ends, owner = [], [], []
    for j, p in enumerate(parents):
        if children[j] or p < 0:
            tips = [joints[c] for c in children[j]] or [joints[j]]
        else:
            direction = joints[j] - joints[p]
            length = max(0.5, reach[j] / max(np.linalg.norm(direction), 1e-12))
            tips = [joints[j] + length * direction]
        for end in tips:
            starts.append(joints[j])
            ends.append(end)
            owner.append(j)
    return np.array(starts), np.array(ends), np.array(owner)


def _reach(mesh, starts, directions, steps: int = 128) -> np.ndarray:
    """How far (K,) each ray from ``starts`` along ``directions`` stays inside the mesh (vertices,
    faces) before it first leaves it, probed every 1/``steps`` of the mesh's diagonal; 0 for a ray
    that starts outside."""
    from zpt_lib.geometry import occupancy

    vertices, faces = mesh
    units = directions / np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-12)
    distances = np.arange(1, steps + 1) * np.linalg.norm(np.ptp(vertices, axis=0)) / steps
    probes = starts[:, None] + distances[None, :, None] * units[:, None]  # (K, S, 3)
    inside = occupancy(vertices, faces, probes.reshape(-1, 3)).reshape(probes.shape[:2])
    first_out = np.where(inside.all(1), steps, np.argmin(inside, axis=1))
    return np.where(first_out > 0, distances[np.maximum(first_out - 1, 0)], 0.0)


def held_bones(vertices, faces, starts, ends, along=(0.25, 0.5, 0.75)) -> np.ndarray:
    """(N, B, bool) the bones that may heat each vertex: every bone, but where the vertex's piece of
    the mesh (:func:`zpt_lib.geometry.mesh_pieces`) is closed and holds some bones and not most (a bone
    is held when most of the points ``along`` it lie inside that piece alone), only those and the
    bones no closed piece holds: a limb built as a box of its own takes its own bone's heat, not the
    neighbour's, held by the neighbour's box, whose end reaches into it; a bone fitted outside the
    mesh (a real character's arm bone run outside its thin arm) still heats the piece it is nearest.
    Open pieces (a robe, a sleeve: their inside is not well defined) keep every bone."""
    from zpt_lib.geometry import mesh_pieces, occupancy

    faces = np.asarray(faces)
    pieces = mesh_pieces(vertices, faces)
    probes = (starts[None] + np.asarray(along)[:, None, None] * (ends - starts)[None]).reshape(-1, 3)
    face_piece = pieces[faces[:, 0]]
    closed = [p for p in np.unique(face_piece) if _closed(faces[face_piece == p])]
    holds = np.array([occupancy(vertices, faces[face_piece == p], probes).reshape(len(along), -1).sum(0) * 2
                      > len(along) for p in closed]).reshape(len(closed), len(starts))  # (P, B)
    unheld = ~holds.any(0)
    allowed = np.ones((len(vertices), len(starts)), bool)
    for piece, held in zip(closed, holds):
        if 0 < held.sum() < len(starts) / 2:
            allowed[pieces == piece] = held | unheld
    return allowed


def _segment_distances(points, starts, ends, chunk: int = 20000) -> np.ndarray:
    """Distance (N, B) from each point to each segment."""
    out = np.empty((len(points), len(starts)))
    along = ends - starts
    for i in range(0, len(points), chunk):
        rel = points[i:i + chunk, None, :] - starts[None]  # (n, B, 3)
        out[i:i + chunk] = np.linalg.norm(_from_segment(rel, along[None]), axis=-1)
    return out


def _from_segment(rel, along):
    """Each point's offset (..., 3) from its nearest point on a segment, given the point relative to
    the segment's start (``rel``) and the segment (``along``: its end minus its start; broadcast)."""
    t = np.clip((rel * along).sum(-1) / np.maximum((along ** 2).sum(-1), 1e-12), 0.0, 1.0)
    return rel - t[..., None] * along


def _cotangent_laplacian(vertices, faces):
    """The cotangent Laplacian (M, M; rows summing to zero, off-diagonal weights >= 0: each cotangent
    clipped to [0, 1e3], so that thin or obtuse triangles of a low-poly mesh keep it an M-matrix and
    the weights within [0, 1]) and each vertex's area (a third of its faces', floored)."""
    import scipy.sparse as sp

    n = len(vertices)
    corners = vertices[faces]  # (F, 3, 3)
    rows, cols, values = [], [], []
    for k in range(3):  # the angle at corner k faces the edge (k+1, k+2)
        a, b = corners[:, (k + 1) % 3] - corners[:, k], corners[:, (k + 2) % 3] - corners[:, k]
        cot = (a * b).sum(1) / np.maximum(np.linalg.norm(np.cross(a, b), axis=1), 1e-12)
        cot = np.clip(cot, 0.0, 1e3) / 2
        i, j = faces[:, (k + 1) % 3], faces[:, (k + 2) % 3]
        rows += [i, j]
        cols += [j, i]
        values += [cot, cot]
    off = sp.coo_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    laplacian = off - sp.diags(np.asarray(off.sum(1)).ravel())
    face_area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1) / 2
    area = np.bincount(faces.ravel(), np.repeat(face_area / 3, 3), minlength=n)
    return laplacian, np.maximum(area, 1e-8)


def carried_parts(vertices, body_vertices, body_parts, n_parts: int):
    """Each vertex's part probabilities (N, n_parts) carried over from a body fitted to the mesh, as
    :func:`carried_weights` carries its skin weights (each vertex votes with its nearest body vertices'
    parts, by inverse distance: a hat takes the head's, a held sword the hand's), and the most likely
    part (N,). On a character at a rest the shape decoder never saw (an A-pose) the decoder's parts
    fall apart, the fitted body's do not (``benchmarks/carried_parts.py``)."""
    one_hot = np.eye(n_parts, dtype=np.float32)[np.asarray(body_parts)]
    probabilities, _ = carried_weights(vertices, body_vertices, one_hot)
    return probabilities, probabilities.argmax(1)


def unposed(vertices, joints, rest_rotations, parents, weights):
    """A mesh resting at ``rest_rotations`` (our skeleton's local rotations (J, 3, 3) of the rest it
    stands in, :func:`read_rest_rotations`), its joints there (J, 3), taken back to a T-pose (#18 item 2:
    the rest undone on the mesh before the shape decoder and the field read it). The joints are carried
    back along the inverse of the rest's world rotations (each bone keeps its length), and each vertex
    is moved by the inverse of its blended T-pose -> rest transform under ``weights`` (N, J): the skin
    weights carried over from the fitted body (:func:`carried_weights`). Returns ``(vertices (N, 3),
    joints (J, 3))`` at the T-pose, float32, in the mesh's order and frame."""
    import torch

    from zpt_lib.skeleton import forward_kinematics

    local, at_rest = np.array(rest_rotations, np.float64), np.asarray(joints, np.float64)
    world, t_pose = [None] * len(parents), np.zeros_like(at_rest)
    for j, p in enumerate(parents):
        world[j] = local[j] if p < 0 else world[p] @ local[j]
        t_pose[j] = at_rest[j] if p < 0 else t_pose[p] + world[p].T @ (at_rest[j] - at_rest[p])
    _, transforms = forward_kinematics(torch.as_tensor(local[None]), t_pose, parents)
    blended = torch.einsum("nj,jrc->nrc", torch.as_tensor(np.asarray(weights, np.float64)), transforms[0])
    points = torch.cat([torch.as_tensor(np.asarray(vertices, np.float64)),
                        torch.ones(len(vertices), 1, dtype=torch.float64)], 1)
    back = torch.linalg.solve(blended, points.unsqueeze(-1)).squeeze(-1)[:, :3]
    return back.numpy().astype(np.float32), t_pose.astype(np.float32)


def carried_share(distance, share: float, reach: float | None = None) -> np.ndarray:
    """How much of each vertex's skin weights (N,) the carried ones make (the rest are the field's):
    ``share`` everywhere or, given a ``reach``, ``share * exp(-(distance / reach)^2)``: trusted where
    the fitted body lies close to the surface, the field's where the mesh goes far beyond any body
    (a big head, a shield, a cape's hem). Mixed by :func:`zpt_lib.ttt.with_carried`."""
    distance = np.asarray(distance, np.float32)
    if reach is None:
        return np.full(len(distance), share, np.float32)
    return (share * np.exp(-(distance / reach) ** 2)).astype(np.float32)
