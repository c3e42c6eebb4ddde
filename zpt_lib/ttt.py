"""Volume-based test-time training (paper Sec. 3.3 and supplementary B; design 4.3).

For each (character, target pose) pair, a copy of the pose field M is fine-tuned for a few Adam
steps (the paper: about 20 at lr 5e-3; ours: 6 at 1e-3, see :class:`TTTConfig`) on

    L_T = 0.05 L_v + 0.01 L_e + 3 L_dr      (the paper: 1 L_dr, on bodies about 1.7 m tall;
                                             animals: 6 L_dr, :data:`CATEGORY_TTT`)

* ``L_v`` (volume): pairs of the character's vertices drawn within one *predicted* part
  (the shape module's P) keep their distance: ``(|xi - xj| - |yi - yj|)^2``;
* ``L_e`` (edge): on the character's own mesh, the relative change of every edge's length,
  ``| |e'| / |e| - 1 |`` summed over a face's three edges, averaged over faces (the 3D-CODED /
  Neural Pose Transfer form; ``TTTConfig.edge_slack`` lets each edge change that much unpenalised);
* ``L_dr`` (driving): the source body, rest -> target pose, with its GT offsets (LBS), so that M
  keeps understanding the pose while it adapts to the character.

Each term has a weight in :class:`TTTConfig` (0 switches it off, for the ablations). What is
fine-tuned is M's skinning-weight head ``W`` and residual head ``R`` (``heads``; ``("R",)`` alone
is 42% faster and gains nothing measurable, ``ttt_sweep_heads.json``): the joints M found on the character (its attention head)
stay as they are. Several poses of one character are fine-tuned in one pass:
every pair has its own copy of the heads (stacked), the objective is the *sum* of the pairs'
objectives, and Adam works elementwise, so batched and one-by-one runs give the same result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zpt_lib.gradients import scaled_backward


@dataclass
class TTTConfig:
    """The paper's schedule and weights, with four changes measured on unseen stylized characters
    (the first sweeps, on test characters: results/ttt_sweep.txt; the validation re-sweep:
    benchmarks/ttt_sweep.py, results/ttt_sweep.json):

    * many samples, drawn so that each point serves both terms: 1,500 faces for the edge term and
      3,000 volume pairs among those faces' vertices. The tuned heads act on every vertex, and
      with 300 faces and 300 pairs the run fitted those few points at the rest's expense (PMD
      worse than without TTT on the evaluation: 2.37 against 2.27); with 1,500 / 3,000, TTT
      improves PMD and ELS (2.191 / 0.965 against 2.266 / 0.955 without it, the fourth sweep);
    * driving weight 3, not 1: our characters are 1 unit tall, the paper's SMPL bodies about 1.7 m,
      so a squared-distance term is 1.7^2 = 2.9 times smaller here for the same relative error
      while the edge term (a ratio) is not;
    * step size 1e-3, not the paper's 5e-3: 5e-3 makes Adam overshoot on our heads (the objective
      rises); 1e-3 lowers it;
    * edge weight 0.003, not 0.01 (humans, since 2026-12-22): re-swept for the session-21 field on
      the validation pools (``ttt_sweep_session21_{stylized,game}.json``, 12 characters x 6 frames,
      the rule written in the README before the runs), 0.003 lowers PMD on stylized (-0.11
      [-0.32, -0.001], nearly all of it one character whose tuning 0.01 sent wrong) and game-like
      characters (-0.021 [-0.037, -0.007]) with ELS no lower. On the test suites (``zpt eval``,
      ``eval_compare_session23.json``) it made no measurable difference but a small gain on the
      game-like one (-0.008 [-0.015, -0.001]). Animals keep 0.01 (not re-swept);
    * 6 steps, not about 20: with the larger samples, steps 9-12 changed PMD by 0.001 and ELS by
      0.002 on the test characters these settings were first swept on; on the validation pool
      (``benchmarks/ttt_sweep.py``, 12 characters x 6 frames, paired intervals) 6 steps are as good
      as 8 (PMD 0.05 lower, interval [-0.10, -0.00]; ELS within 0.002) and a quarter faster, while
      5 steps, or fewer samples, lower ELS measurably. ``steps=20`` gives the paper's schedule.

    The driving body is skinned about its own rig's joints (``driving_joints="rig"``), not the ones
    M's joint head finds on it: with those, M's error on the driving body is mostly the joint head's
    (0.83 against 0.08 with the rig's joints on a validation run pose, ``benchmarks/ttt_edges.py``),
    which the tuned heads W and R then learned to make up for, and carried onto characters that do
    not share it (on clothed validation humans, whose bodies are the driving body's kind, TTT cost
    PMD, most of it on the lower legs of run and squat frames). On the validation pools (``benchmarks/ttt_sweep.py``,
    records ``ttt_sweep_driving_joints*.json``): stylized PMD -0.09 [-0.20, +0.04] on 12 characters
    and -0.14 [-0.20, -0.07] on 24 others, ELS +0.004; clothed -0.20 [-0.31, -0.08]; hippos no
    measurable difference.

    ``layers``: how many of each tuned head's last linear layers are tuned (None: all); tuning
    only the last 2 is faster but gains much less (the sweep). The sample counts keep one pair
    under a second on 2 CPU cores (benchmarks/ttt.py).

    Tried for speed on the validation pool and not taken, none as good by the same rule (records
    ``ttt_sweep_rings.json``, ``ttt_sweep_steps.json``, ``ttt_sweep_layers.json``): the faces drawn as
    whole one-rings (``face_rings``: half the points for as many faces, 40% faster, but ELS 0.016
    lower and PMD 0.18 higher: the tuning fits the patches it sees at the rest's expense, as with
    too few faces), 4 or 5 steps with a larger step size, tuning the last 3 layers (25% faster, PMD
    up to +0.07), and 1,200 faces with 2,400 pairs (12% faster, PMD interval reaching +0.037). Nor
    one head alone (``heads``, record ``ttt_sweep_heads.json``): R alone (42% faster) is no better
    than no TTT (PMD +0.10 [-0.03, +0.27], ELS -0.010 against both heads), W alone (20% faster) keeps
    the PMD (-0.015 [-0.030, -0.000]) but lowers ELS by 0.003 [0.002, 0.0035]: W's weights carry
    TTT's gain, R the rest of its smoothing."""

    steps: int = 6
    lr: float = 1e-3
    heads: tuple = ("W", "R")
    layers: int | None = None
    w_volume: float = 0.05
    w_edge: float = 0.003
    w_driving: float = 3.0
    volume_pairs: int = 3000
    edge_faces: int = 1500
    driving_points: int = 300
    face_rings: bool = False
    #: How much an edge may stretch or shrink (a share of its rest length) before the edge term
    #: counts it: 0, the paper's term, pulls every edge towards its rest length, which a skinned
    #: body does not keep where limbs bend (1.8-2.7% on average on clothed validation humans,
    #: ``ttt_edges_clothed.json``); with a slack only the change beyond it is penalised. Measured on
    #: the validation pools and not taken (``ttt_sweep_slack_{clothed,hippo}.json``): on clothed
    #: humans 0.03 lowers PMD (-0.033 [-0.058, -0.008]) and ELS too (lower end -0.0022), on plain
    #: hippos no slack makes a measurable difference.
    edge_slack: float = 0.0
    #: The joints the driving body is skinned about in the driving term: "rig" (its own rig's,
    #: which it has) or "predicted" (M's joint head on it, as on the character; before 2026-12-21).
    driving_joints: str = "rig"
    #: The step size of a shift of the mixed-in weights' share (:func:`with_carried`; one shift per
    #: pose copy, every vertex's share moved by it), tuned beside the heads; with 6 Adam steps a step
    #: size ``s`` moves it by up to about ``6 s``; 0: the share stays as ``prepare`` set it and TTT tunes
    #: M's part of the weights only (as before session 30). 0.05 was chosen on the validation pools with
    #: bone heat's quarter share (``prepare(..., weights="heat")``; ``benchmarks/skin_weights.py`` round 5,
    #: ``skin_weights_round5.json``: TTT raises the witch's share, 4.35 -> 3.83, and lowers the game-like
    #: characters', +0.04 -> +0.02 against M's weights). With M's weights alone (the default) there is no
    #: share and nothing changes; the carried weights (``weights="carried"``) have theirs tuned too, which
    #: their round 3 did not measure.
    share_lr: float = 0.05
    #: The bone term's weight (0: off, the paper's TTT): points that one bone of the character's
    #: fitted skeleton alone carries (:attr:`Subject.bone_anchors`, :func:`zpt_lib.joint_fit.bone_anchors`)
    #: are pulled to where that bone's rigid motion puts them in the pose, ``|y - T_b x|^2`` (as the
    #: driving term, in the character's frame). The paper's terms hold the surface together and keep
    #: M near the driving body; none says where the character's own limbs go, so TTT could smooth a
    #: pose but not correct it (on the real validation characters its PMD change was the edge term's).
    #: A weight above 0 needs a subject with anchors (``fine_tune`` says so). Measured on the validation
    #: pools (``benchmarks/ttt_bones.py``, ``ttt_bones.json``, session 31) and left off: it lowers the
    #: witch's PMD a lot (4.83 -> 3.39 with weight 1 and anchors at 0.8) but not the adventurer's
    #: (2.28 -> 2.36), costs the game-like pool (+0.07 [+0.01, +0.12]) and the real pool's ELS
    #: (-0.008 [-0.016, -0.000]): the geometry's bones are better than M where M is lost, worse where
    #: M knows the shape, as bone heat's weights were (``benchmarks/skin_weights.py`` round 4).
    w_bones: float = 0.0
    seed: int = 0

    @classmethod
    def for_category(cls, category: str = "human", **changes) -> "TTTConfig":
        """The defaults of a model category (:data:`CATEGORY_TTT`), with ``changes`` over them."""
        if category not in CATEGORY_TTT:
            raise ValueError(f"no TTT defaults for category {category!r}: choose among {', '.join(CATEGORY_TTT)}")
        return cls(**{**CATEGORY_TTT[category], **changes})


#: Each category's changes to the defaults above. Animals: driving weight 6. On plain validation
#: hippos TTT cost PMD (+0.095 [+0.065, +0.120] against none), from the edge term's pull to rest
#: edge lengths that the skinned GT does not keep; a stronger driving term lowers PMD on plain
#: (-0.015 [-0.025, -0.005]) and stylized (-0.024 [-0.041, -0.007]) validation hippos with ELS
#: within 0.002 (the rule written before the run; records ``ttt_sweep_hippo_weights*.json``);
#: weight 10 lowers ELS by more. Edge weight 0.01, as before the humans' re-sweep (not re-swept on animals).
CATEGORY_TTT = {"human": {}, "quadruped": {"w_driving": 6.0, "w_edge": 0.01}}


@dataclass
class Subject:
    """A mesh as M sees it, computed once: vertices, faces, parts, shape code, point features and
    the joints M finds on it; a rig (skin weights, joints, parents) only for the driving body.
    ``carried_weights`` (N, J) and ``carried_share`` (N,): skin weights carried over from a body
    fitted to the mesh and how much of each vertex's weights they make (:func:`with_carried`;
    put in by :func:`zpt_lib.pipeline.prepare`), or None: M's weights alone."""

    vertices: np.ndarray
    faces: np.ndarray
    parts: np.ndarray
    code: np.ndarray
    features: object  # torch (N, F)
    joints: object  # torch (1, J, 3)
    skin_weights: np.ndarray | None = None
    rig_joints: np.ndarray | None = None
    rig_parents: np.ndarray | None = None
    carried_weights: np.ndarray | None = None
    carried_share: np.ndarray | None = None
    bone_anchors: np.ndarray | None = None  # (N,) the joint whose bone alone carries a vertex, -1 where none does


def carried_mix(subject: Subject, index=slice(None)):
    """The carried weights (n, J) and their shares (n, 1) of a subject's points ``index``, as torch
    tensors, or None where the subject has none; taken once, outside any loop over steps."""
    import torch

    if subject.carried_weights is None:
        return None
    return (torch.as_tensor(np.asarray(subject.carried_weights[index], np.float32)),
            torch.as_tensor(np.asarray(subject.carried_share[index], np.float32))[:, None])


def with_carried(field_weights, mix, params=None):
    """M's skin weights (B, n, J, torch) mixed with a :func:`carried_mix`: ``(1 - a) M + a carried``,
    ``a`` per vertex (:func:`zpt_lib.joint_fit.carried_share`); M's as they are when ``mix`` is None.
    Where the tuned ``params`` hold a :data:`SHARE_SHIFT` (B, 1) (``TTTConfig.share_lr``), each pose's
    copy moves every vertex's share by it (clipped to [0, 1])."""
    if mix is None:
        return field_weights
    carried, share = mix
    if params is not None and SHARE_SHIFT in params:
        share = (share + params[SHARE_SHIFT][:, None, :]).clamp(0.0, 1.0)
    return (1 - share) * field_weights + share * carried


def make_subject(field, vertices, faces, code, parts=None, skin_weights=None, rig_joints=None, rig_parents=None,
                 chunk: int = 20000) -> Subject:
    """Features and joints of a mesh under ``field`` (no gradients: the shape features are frozen)."""
    import torch

    x = torch.as_tensor(np.asarray(vertices, np.float32))[None]
    s = torch.as_tensor(np.asarray(code, np.float32)).reshape(1, -1)
    with torch.no_grad():
        feats = torch.cat([field.features(x[:, a:a + chunk], s) for a in range(0, x.shape[1], chunk)], 1)
        joints = field.joints(x, feats)  # as pose.character_joints, from the features just computed
    feats = feats[0]
    return Subject(np.asarray(vertices, np.float32), np.asarray(faces, np.int64),
                   None if parts is None else np.asarray(parts), np.asarray(code, np.float32), feats, joints,
                   skin_weights, rig_joints, rig_parents)


def first_tuned_layers(field, heads=("W", "R"), layers: int | None = None) -> dict:
    """For each of M's heads W and R, the index (in its ``nn.Sequential``) of the first layer that
    test-time training tunes: the start of its last ``layers`` linear layers (None: all of them),
    or past its end when the head is not tuned at all."""
    from torch import nn

    starts = {}
    for name in ("W", "R"):
        seq = getattr(field, name)
        linear = [i for i, layer in enumerate(seq) if isinstance(layer, nn.Linear)]
        starts[name] = len(seq) if name not in heads else linear[-layers] if layers else 0
    return starts


def head_copies(field, n: int, heads=("W", "R"), layers: int | None = None) -> dict:
    """``n`` stacked copies of the weights that test-time training tunes, ready to be optimised:
    the last ``layers`` linear layers (None: all) of each head in ``heads``."""
    starts = first_tuned_layers(field, heads, layers)
    return {k: v.detach().unsqueeze(0).repeat(n, *([1] * v.dim())).requires_grad_(True)
            for k, v in field.named_parameters()
            if k.split(".")[0] in heads and int(k.split(".")[1]) >= starts[k.split(".")[0]]}


@dataclass
class _Samples:
    """The points one TTT run looks at, drawn once (seeded): a few thousand, not the whole mesh."""

    points: np.ndarray  # character vertex indices evaluated each step
    pair_i: np.ndarray  # volume pairs, as indices into ``points``
    pair_j: np.ndarray
    faces: np.ndarray  # edge-loss faces, as indices into ``points``
    rest_edges: np.ndarray  # (F, 3) rest lengths
    driving: np.ndarray  # driving-body vertex indices


def _draw(character: Subject, body: Subject, cfg: TTTConfig) -> _Samples:
    """Faces for the edge term, then volume pairs among those faces' vertices (both ends in one
    predicted part): every point evaluated serves both terms."""
    rng = np.random.default_rng(cfg.seed)
    usable = _faces_with_edges(character)
    count = min(cfg.edge_faces, len(usable))
    chosen_faces = _face_rings(character.faces, usable, count, rng) if cfg.face_rings \
        else rng.choice(usable, count, replace=False)
    faces = character.faces[chosen_faces]
    points, local_faces = np.unique(faces.ravel(), return_inverse=True)
    parts = character.parts[points]
    labels, counts = np.unique(parts, return_counts=True)
    labels, counts = labels[counts >= 2], counts[counts >= 2]
    chosen = rng.choice(labels, cfg.volume_pairs, p=counts / counts.sum())
    i, j = (_member_of(parts, chosen, rng) for _ in range(2))
    v = character.vertices
    rest_edges = np.stack([np.linalg.norm(v[faces[:, (k + 1) % 3]] - v[faces[:, k]], axis=1) for k in range(3)], 1)
    driving = rng.choice(len(body.vertices), min(cfg.driving_points, len(body.vertices)), replace=False)
    return _Samples(points, i, j, local_faces.reshape(-1, 3), np.maximum(rest_edges, 1e-9), driving)


def _face_rings(faces, usable, count: int, rng) -> np.ndarray:
    """``count`` of the ``usable`` faces, drawn as whole one-rings (every usable face around a
    vertex) of vertices taken in a random order. Faces drawn one by one share few corners (1,500
    of them touch about 3,300 vertices of a 5k-vertex mesh), and the tuned heads run on every
    corner at each step; rings share them (about half as many corners for as many faces)."""
    corners = faces[usable].ravel()  # corner k belongs to face usable[k // 3]
    rank = np.empty(int(corners.max()) + 1, np.int64)
    rank[rng.permutation(len(rank))] = np.arange(len(rank))  # the order in which vertices are taken
    in_order = np.argsort(rank[corners], kind="stable")  # corners grouped by vertex, ring by ring
    ring_faces = usable[in_order // 3]
    _, first = np.unique(ring_faces, return_index=True)  # a face counts in the first ring it is in
    return ring_faces[np.sort(first)[:count]]


def _member_of(parts, chosen, rng) -> np.ndarray:
    """For each label in ``chosen``, one of the indices with that label in ``parts``, uniformly at
    random: the draws ``[rng.choice(np.flatnonzero(parts == c)) for c in chosen]`` would make, in
    one call instead of a Python loop (6,000 of them took about 70 ms of a 0.5 s transfer)."""
    by_label = np.argsort(parts, kind="stable")  # each label's indices together, ascending
    sorted_parts = parts[by_label]
    first = np.searchsorted(sorted_parts, chosen)
    size = np.searchsorted(sorted_parts, chosen, side="right") - first
    return by_label[first + rng.integers(0, size)]


def _faces_with_edges(character: Subject) -> np.ndarray:
    """Indices of the faces whose three edges have a length: the edge term divides by the rest
    length, and a zero-length edge (a degenerate face, common in remeshed or welded meshes) would
    make its ratio all rounding noise, which then steers the whole tuning (a stylized test
    character's PMD went from 2.4 to 5.7 with TTT on one CPU and not on another)."""
    v, f = character.vertices, character.faces
    shortest = np.min([np.linalg.norm(v[f[:, (k + 1) % 3]] - v[f[:, k]], axis=1) for k in range(3)], axis=0)
    usable = np.flatnonzero(shortest > 1e-6 * float(np.ptp(v, axis=0).max()))
    return usable if len(usable) else np.arange(len(f))


def driving_targets(prior, body: Subject, pose_codes, index):
    """GT offsets (B, n, 3) of the driving body's vertices ``index`` in each pose: LBS with the
    codes' decoded rotations on the body's own rig."""
    import torch

    from zpt_lib.skeleton import lbs

    with torch.no_grad():
        rotations = prior.decode(torch.as_tensor(np.asarray(pose_codes, np.float32)))
        rest = torch.as_tensor(body.vertices[index])
        posed, _ = lbs(rest, torch.as_tensor(body.skin_weights[index], dtype=torch.float32), rotations,
                       body.rig_joints.astype(np.float32), body.rig_parents)
    return posed - rest


class _Pair:
    """The tensors of one TTT run (B poses of one character), built once. The layers of W and R
    that stay frozen are run here, once: each step only runs the tuned layers on their output."""

    def __init__(self, field, character: Subject, body: Subject, pose_codes, samples: _Samples, cfg: TTTConfig):
        import torch

        B = len(pose_codes)
        self.m = torch.as_tensor(np.asarray(pose_codes, np.float32))
        self.samples = samples
        self.targets = driving_targets(field.prior, body, pose_codes, samples.driving)
        self.rest_edges = torch.as_tensor(samples.rest_edges, dtype=torch.float32)
        self.edge_slack = cfg.edge_slack
        self.starts = first_tuned_layers(field, cfg.heads, cfg.layers)
        if cfg.driving_joints not in ("predicted", "rig"):
            raise ValueError(f"driving_joints must be 'predicted' or 'rig', got {cfg.driving_joints!r}")
        body_joints = torch.as_tensor(np.asarray(body.rig_joints, np.float32))[None] \
            if cfg.driving_joints == "rig" else body.joints
        self.sides = []
        for subject, index, joints in ((character, samples.points, character.joints),
                                       (body, samples.driving, body_joints)):
            x = torch.as_tensor(subject.vertices[index])[None].expand(B, -1, -1)
            feats = subject.features[index][None].expand(B, -1, -1)
            joints = joints.expand(B, -1, -1)
            with torch.no_grad():  # neither the joints' motions nor the frozen layers change per step
                motions = field.joint_motions(self.m, joints)
                w_in = field.head("W", feats, stop=self.starts["W"])
                r_in = field.head("R", field.residual_input(feats, self.m), stop=self.starts["R"])
            self.sides.append((x, feats, joints, motions, w_in, r_in, carried_mix(subject, index)))
        _, character_transforms = self.sides[0][3]  # the character side's (rotations, transforms)
        self.anchored, self.anchor_targets = bone_targets(character, samples.points, character_transforms)

    def offsets(self, field, side: int, params):
        import torch

        x, feats, joints, motions, w_in, r_in, mix = self.sides[side]
        weights = with_carried(torch.softmax(field.head("W", w_in, params, start=self.starts["W"]), dim=-1), mix,
                               params)
        skinned = field.skin(x, feats, self.m, joints, weights=weights, motions=motions)[0]
        return skinned - x + field.head("R", r_in, params, start=self.starts["R"])


def bone_targets(character: Subject, points, transforms):
    """For the bone term: which of the sampled ``points`` (character vertex indices) are anchored to
    a bone (indices into ``points``), and where that bone's rigid motion in each pose (the
    character's joint ``transforms`` (B, J, 4, 4)) puts them (B, n, 3); ``(None, None)`` without anchors."""
    import torch

    if character.bone_anchors is None:
        return None, None
    bone = np.asarray(character.bone_anchors)[points]
    anchored = np.flatnonzero(bone >= 0)
    if len(anchored) == 0:
        return None, None
    x = torch.as_tensor(character.vertices[points[anchored]])
    carried = transforms[:, torch.as_tensor(bone[anchored])]  # (B, n, 4, 4)
    return anchored, (carried[..., :3, :3] @ x[None, :, :, None]).squeeze(-1) + carried[..., :3, 3]


def tuning_pair(field, character: Subject, body: Subject, pose_codes, cfg: TTTConfig = TTTConfig()) -> _Pair:
    """What one TTT run looks at, drawn and computed once: the character's sampled faces and
    volume pairs, the driving body's points and their targets in each pose (B, latent), and the
    frozen layers' output. :func:`ttt_losses` then scores any copy of the tuned heads on it."""
    pose_codes = np.asarray(pose_codes, np.float32).reshape(-1, field.prior.config.latent_dim)
    return _Pair(field, character, body, pose_codes, _draw(character, body, cfg), cfg)


def ttt_losses(field, pair: _Pair, params) -> dict:
    """The three TTT terms, one value per pose (B,), unweighted; a fourth, "bones", where the subject
    has bone anchors (:attr:`TTTConfig.w_bones`)."""
    import torch

    s = pair.samples
    x = pair.sides[0][0]
    y = x + pair.offsets(field, 0, params)
    rest_d = (x[:, s.pair_i] - x[:, s.pair_j]).norm(dim=-1)
    new_d = (y[:, s.pair_i] - y[:, s.pair_j]).norm(dim=-1)
    volume = ((rest_d - new_d) ** 2).mean(-1)
    f = torch.as_tensor(s.faces)
    edges = torch.stack([(y[:, f[:, (k + 1) % 3]] - y[:, f[:, k]]).norm(dim=-1) for k in range(3)], -1)
    edge = ((edges / pair.rest_edges - 1).abs() - pair.edge_slack).clamp(min=0).sum(-1).mean(-1)
    driving = ((pair.offsets(field, 1, params) - pair.targets) ** 2).sum(-1).mean(-1)
    terms = {"volume": volume, "edge": edge, "driving": driving}
    if pair.anchored is not None:
        terms["bones"] = ((y[:, pair.anchored] - pair.anchor_targets) ** 2).sum(-1).mean(-1)
    return terms


def objective(terms: dict, cfg: TTTConfig):
    """``L_T`` per pair (B,): the weighted sum of the terms switched on."""
    total = cfg.w_volume * terms["volume"] + cfg.w_edge * terms["edge"] + cfg.w_driving * terms["driving"]
    return total + cfg.w_bones * terms["bones"] if cfg.w_bones > 0 and "bones" in terms else total


def fine_tune(field, character: Subject, body: Subject, pose_codes, cfg: TTTConfig = TTTConfig(),
              shared: bool = False):
    """Fine-tune one copy of M's tuned heads per pose code (B, latent) on ``character``, or with
    ``shared`` one copy for all of them (the pairs' objectives summed: a clip tuned once).

    Returns ``(params, history)``: the stacked heads (B copies, or 1 when shared; pass to
    :func:`deform_with`) and, per step, the per-pair terms and objective (numpy arrays of length B).
    Each copy returned is the one of the step with its lowest objective: where Adam overshoots
    and the objective rises (it did on one pair of a stylized test character: edge term 0.33 to
    1.31, PMD 3.3 to 9.5), the tuning keeps what it had instead of what it ended with.
    """
    import torch

    if cfg.w_bones > 0 and character.bone_anchors is None:
        raise ValueError("TTTConfig.w_bones > 0 needs the subject's bone anchors (Subject.bone_anchors, from "
                         "zpt_lib.joint_fit.bone_anchors on its fitted joints): without them there is no bone term")
    pose_codes = np.asarray(pose_codes, np.float32).reshape(-1, field.prior.config.latent_dim)
    B = len(pose_codes)
    pair = tuning_pair(field, character, body, pose_codes, cfg)
    params = head_copies(field, 1 if shared else B, cfg.heads, cfg.layers)
    groups = [{"params": list(params.values()), "lr": cfg.lr}]
    if cfg.share_lr > 0 and character.carried_weights is not None:  # the mixed weights' share tuned too
        params[SHARE_SHIFT] = torch.zeros(1 if shared else B, 1, requires_grad=True)
        groups.append({"params": [params[SHARE_SHIFT]], "lr": cfg.share_lr})
    best = {k: v.detach().clone() for k, v in params.items()}
    best_objective = torch.full((1 if shared else B,), float("inf"))
    opt = torch.optim.Adam(groups)
    history = []
    for step in range(cfg.steps + 1):
        terms = ttt_losses(field, pair, for_each_pose(params, B))
        total = objective(terms, cfg)
        history.append({k: v.detach().numpy().copy() for k, v in {**terms, "objective": total}.items()})
        mine = total.detach().sum(0, keepdim=True) if shared else total.detach()
        better = mine < best_objective  # the copies whose objective is the lowest so far
        best_objective = torch.where(better, mine, best_objective)
        for k, v in params.items():
            best[k][better] = v.detach()[better]
        if step == cfg.steps:
            break  # the last entry measures the final weights
        opt.zero_grad()
        scaled_backward(total.sum(), params.values())  # a sum: each pair's copy gets exactly its own gradient
        opt.step()
    return best, history


#: The key of the mixed weights' share shift among the tuned parameters (``TTTConfig.share_lr``).
SHARE_SHIFT = "share_shift"

#: Poses one tuning for a whole clip (or a rig) looks at: at most this many, spread over it.
TUNING_POSES = 10

#: A clip tuned once (``zpt_lib.pipeline.transfer_clip(..., ttt_once=True)``): ``CLIP_KEYS`` key
#: frames (:func:`key_poses`) get the per-frame path's own tuning, each in its own copy of the heads,
#: and every frame is posed with a blend of the keys' copies (:func:`key_pose_weights`,
#: ``CLIP_SOFTNESS``). Chosen on validation clips (``benchmarks/clip_tuning.py``, round 4; rule: every
#: clip within 2% of the per-frame path's PMD and ELS). The earlier way, one shared copy per group of
#: similar frames, was 9% worse on a fast 100-frame kick: its one copy could not fit both the rising
#: and the lifted leg (round 3).
CLIP_KEYS = 12
CLIP_SOFTNESS = 1.0


def tuning_poses(codes, count: int = TUNING_POSES) -> np.ndarray:
    """At most ``count`` of the pose codes (T, latent), evenly spread over them."""
    codes = np.asarray(codes, np.float32)
    return codes[np.linspace(0, len(codes) - 1, min(count, len(codes))).astype(int)]


def key_poses(codes, count: int = CLIP_KEYS) -> np.ndarray:
    """Indices of at most ``count`` key frames of a clip's pose codes (T, latent), spread over code
    space rather than over time: the frame nearest the clip's mean first, then each time the frame
    farthest from the keys chosen (farthest-point sampling). A clip that stands still for 60 frames
    and kicks for 20 puts nearly all its keys in the kick. Repeated codes are never chosen twice."""
    codes = np.asarray(codes, np.float64)
    keys = [int(np.linalg.norm(codes - codes.mean(0), axis=1).argmin())]
    distance = np.linalg.norm(codes - codes[keys[0]], axis=1)
    while len(keys) < min(count, len(codes)) and distance.max() > 0:
        keys.append(int(distance.argmax()))
        distance = np.minimum(distance, np.linalg.norm(codes - codes[keys[-1]], axis=1))
    return np.array(keys)


def key_pose_weights(codes, key_codes, softness: float = CLIP_SOFTNESS) -> np.ndarray:
    """How much each key's tuned heads count for each frame (T, K), rows summing to 1: a Gaussian
    of the frame's code distance to the key, its width ``softness`` times the median distance from
    a key to its nearest other key, so that the heads change smoothly from frame to frame. ``softness``
    0: each frame takes its nearest key's heads."""
    codes, key_codes = np.asarray(codes, np.float64), np.asarray(key_codes, np.float64)
    distance = np.linalg.norm(codes[:, None] - key_codes[None], axis=-1)
    nearest = distance.min(1, keepdims=True)
    if softness <= 0 or len(key_codes) == 1:
        return (distance == nearest).astype(np.float64) / (distance == nearest).sum(1, keepdims=True)
    between = np.linalg.norm(key_codes[:, None] - key_codes[None], axis=-1)
    np.fill_diagonal(between, np.inf)
    width = softness * np.median(between.min(1))
    weights = np.exp(-(distance ** 2 - nearest ** 2) / (2 * width ** 2))  # relative to the nearest: no underflow
    return weights / weights.sum(1, keepdims=True)


def blend_heads(params: dict, weights) -> dict:
    """Per-frame heads (T copies) as the ``weights`` (T, K) blend of K tuned copies: all start from
    the same trained heads and move a little, so a blend of copies is a blend of their changes."""
    import torch

    weights = torch.as_tensor(np.asarray(weights), dtype=next(iter(params.values())).dtype)
    return {k: torch.einsum("tk,k...->t...", weights, v) for k, v in params.items()}


def for_each_pose(params, n: int):
    """Tuned heads for ``n`` poses: per-pose copies as they are, one shared copy seen ``n`` times."""
    if params is None or next(iter(params.values())).shape[0] == n:
        return params
    return {k: v.expand(n, *v.shape[1:]) for k, v in params.items()}


def deform_with(field, character: Subject, pose_codes, params=None, chunk: int = 20000) -> np.ndarray:
    """All the character's vertices posed (B, N, 3) by M, with tuned heads ``params`` (from
    :func:`fine_tune`: one copy per pose, or one shared copy) or, when None, M as trained."""
    import torch

    pose_codes = np.asarray(pose_codes, np.float32).reshape(-1, field.prior.config.latent_dim)
    B = len(pose_codes)
    params = for_each_pose(params, B)
    m = torch.as_tensor(pose_codes)
    s = torch.as_tensor(character.code)[None].expand(B, -1)
    joints = character.joints.expand(B, -1, -1)
    out = np.empty((B, len(character.vertices), 3), np.float32)
    with torch.no_grad():
        for a in range(0, len(character.vertices), chunk):
            x = torch.as_tensor(character.vertices[a:a + chunk])[None].expand(B, -1, -1)
            feats = character.features[a:a + chunk][None].expand(B, -1, -1)
            mix = carried_mix(character, slice(a, a + chunk))
            weights = None if mix is None else with_carried(torch.softmax(field.head("W", feats, params), dim=-1),
                                                            mix, params)
            out[:, a:a + chunk] = (x + field(x, s, m, joints=joints, feats=feats, params=params,
                                             weights=weights)["offsets"]).numpy()
    return out


# ---------------------------------------------------------------------------------------------
# The driving body: the source body of L_dr (a human, or an animal for the quadruped models),
# shipped beside the pose field
# ---------------------------------------------------------------------------------------------

def save_driving_body(path, body, code) -> None:
    """Write a rigged training body (a Character) and its shape code: the body (a human, or an
    animal) that test-time training poses by LBS for its driving loss. Skin weights are kept sparse (the 4 largest)."""
    from zpt_lib.io import atomic_path

    order = np.argsort(-body.skin_weights, axis=1)[:, :4]
    values = np.take_along_axis(body.skin_weights, order, axis=1)
    values = values / values.sum(1, keepdims=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, vertices=body.vertices, faces=body.faces, parts=body.parts,
                                weight_index=order.astype(np.uint8), weight_value=values.astype(np.float32),
                                joints=body.joints, joint_parents=body.joint_parents, code=np.asarray(code, np.float32),
                                name=np.array(body.name))


def load_driving_body(field, path) -> Subject:
    """Read :func:`save_driving_body`'s file into a :class:`Subject` for ``field``."""
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no driving body; it is written by 'zpt train pose' beside the pose field")
    with np.load(path) as z:
        n, j = len(z["vertices"]), len(z["joints"])
        weights = np.zeros((n, j), np.float32)
        np.put_along_axis(weights, z["weight_index"].astype(np.int64), z["weight_value"], axis=1)
        return make_subject(field, z["vertices"], z["faces"], z["code"], parts=z["parts"], skin_weights=weights,
                            rig_joints=z["joints"], rig_parents=z["joint_parents"])
