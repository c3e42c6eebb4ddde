"""The evaluation behind ``zpt eval`` (paper section 4, Tables 1, 2 and 4; design section 5).

Every method runs on the same (character, pose) pairs, and every number is measured in the GT rest
mesh's normalised frame (height 1, bounding box centred):

* ``stylized`` (the paper's Mixamo role): unseen generated stylized test characters x frames of
  held-out motion clips; GT = the character's own rig posed by the frame's rotations.
* ``clothed`` (the MGN role): the clothed test pool, the same way.
* ``ablation`` (Table 4's role): the stylized pairs again, with the full method beside each of its
  parts removed. The paper ran it on MGN; we run it on the stylized characters, where the inverse
  constraint is meant to matter (their parts are learnt without labels) and TTT has most to fix.
* ``parts`` (Table 2's role): the share of vertices whose predicted part is the GT part, on the
  characters of the suites above and on every rigged realdata humanoid.
* ``real``: each rigged realdata glTF with animation clips (Knight, CesiumMan). GT = the file's own
  skinning at a clip frame, with the root's travel and heading taken out (our poses are root-relative
  and face forward, as every pose code is); the pose = the clip frame read as ``zpt transfer`` reads
  any rigged source (:func:`zpt_lib.retarget.code_from_motion`: each bone's turn from the rig's own
  rest); our transfer starts from the rest mesh with the rig removed.
* ``hippo`` (Table 3's role, quadruped models): the held-out hippo bodies (heavier and shorter-legged
  than every training animal) x frames of held-out quadruped clips; GT = their own rig.
  ``stylized-hippo``: the stylized hippo test pool (cartoon proportions, antlers, hats...) the same way.
* ``real-quadruped``: the realdata animals. Husky <-> Wolf cross-character: GT = the target animal
  posed by its own rig with the source animal's joint rotations copied by name (they share a
  skeleton), the pose = the source's clip frame retargeted to our skeleton; the Fox with its own clips.

Methods: ``do_nothing`` (the rest mesh: a high ELS with a large PMD, printed beside every table),
``ours`` (shape code fitted, the rest estimated and the pose taken relative to it
(:mod:`zpt_lib.rest`; humans), M, test-time training), ``ours_t_pose_rest`` (the same with the rest
read as a T-pose, as the paper does: the real suite), ``ours_no_ttt``, ``ours_no_inverse`` (shape
module trained without the inverse constraint, and a pose field trained on its features),
``ours_no_volume`` / ``ours_no_edge`` / ``ours_no_driving`` (that TTT term off), and
``skinning_transfer`` (:mod:`zpt_lib.baselines`), and ``rig_export``: the rig ``zpt rig`` hands over
(:mod:`zpt_lib.rig_export`: M's joints, its weights tuned by TTT over the pair's poses, 4 per vertex,
rigid pieces) posed by the pose's decoded rotations with plain linear blend skinning, as a game
engine plays it; ``paper_mlp_field``: the paper's M as written, a plain MLP ``[x, s, m] -> dx``
trained on the same pairs for the same steps as ours (:class:`zpt_lib.pose.PaperFieldConfig`; the
human one on those of the field before session 21, without its game-like copies), given the
character's shape code fitted by the decoder it was trained with (``shape_paper_mlp_<category>.pt``
beside it when that is not the shipped one: :data:`PAPER_MLP_SHAPE`), without test-time training
(compare it with ``ours_no_ttt``: the two fields alone; ``field_comparisons`` in the report). Every method gets the same pose code.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from zpt_lib.config import REALDATA, REPO_ROOT
from zpt_lib.geometry import turn_about_y

#: The `real` suite: every rigged humanoid of the developer set (examples/realdata/PROVENANCE.md). Those with
#: clips give (character, frame) pairs, GT their own skinning; all of them give parts. None is in the shipped
#: models' training sets; a shape decoder trained on some (``zpt_lib.train.REAL_SHAPE_TRAINING``) is evaluated
#: without them (:func:`real_suite`).
REAL_HUMANOIDS = ["quaternius/KnightCharacter.glb", "quaternius/Adventurer_male.glb",
                  "quaternius/Witch_female.glb", "khronos/CesiumMan.glb",
                  "quaternius/Cyberpunk_Enemy_2Legs.glb", "quaternius/Cyberpunk_Enemy_Large.glb",
                  "quaternius/Space_Astronaut_BarbaraTheBee.glb", "quaternius/Space_Astronaut_FernandoTheFlamingo.glb",
                  "quaternius/Space_Astronaut_FinnTheFrog.glb", "quaternius/Space_Astronaut_RaeTheRedPanda.glb",
                  "quaternius/Space_Enemy_Large.glb", "quaternius/Space_Mech_BarbaraTheBee.glb",
                  "quaternius/Space_Mech_FinnTheFrog.glb"]
NO_INVERSE = {"folder": REPO_ROOT / "checkpoints" / "no_inverse",
              "shape": REPO_ROOT / "checkpoints" / "shape_human_no_inverse.pt"}

#: The shape decoder whose codes the paper's MLP was trained on, when it is not the folder's own
#: ``shape_<category>.pt`` (a code is only meaningful to the decoder that fitted it); absent: the folder's.
PAPER_MLP_SHAPE = "shape_paper_mlp_{category}.pt"

#: realdata animal -> the animal whose clips pose it (None: its own clips)
REAL_QUADRUPEDS = {"quaternius/Husky.glb": "quaternius/Wolf.glb", "quaternius/Wolf.glb": "quaternius/Husky.glb",
                   "khronos/Fox.glb": None}

TTT_CHANGES = {"ours": {}, "ours_no_volume": {"w_volume": 0.0}, "ours_no_edge": {"w_edge": 0.0},
               "ours_no_driving": {"w_driving": 0.0}, "ours_no_inverse": {}, "ours_t_pose_rest": {}}
#: The real suites' references made from the character's own rig (what no method is given): the GT
#: rig posed by the decoded pose, with its rest taken as our T-pose (what M assumes), or with its
#: rest pose known (each limb turned from where the rig rests to where the decoded pose puts it).
RIG_REFERENCES = ("gt_rig_by_code", "gt_rig_by_code_rest_known")
#: ... and ours given the pose relative to the rig's rest (the rest read off the GT rig, which no
#: method is given: how much a rest-pose estimate could bring).
REAL_REFERENCES = (*RIG_REFERENCES, "ours_rest_known", "ours_arms_told")
#: ... and ours given that rest and the rig's own joints in place of the fitted ones (what the joints
#: cost; the rest of the gap to ``gt_rig_by_code_rest_known`` is the weights'): run by
#: ``benchmarks/real_error_sources.py``, not by every evaluation.
JOINT_REFERENCE = "ours_rig_joints"
REFERENCE_NOTES = {"gt_rig_by_code": "the character's own rig posed by the decoded pose, its rest taken as our T-pose",
                   "gt_rig_by_code_rest_known": "the same, each limb whose rest is a pose (T or A arms, a stance) "
                                                "turned from the rig's rest instead",
                   "ours_rest_known": "ours given the pose relative to the rig's rest",
                   "ours_arms_told": "ours with the upper arms' rest told (the rig's angle, zpt transfer --rest-arms), "
                                     "not estimated: what a user who knows it gets",
                   JOINT_REFERENCE: "the same with the rig's joints in place of the fitted ones"}
MAIN_METHODS = ("do_nothing", "ours", "ours_no_ttt", "skinning_transfer", "rig_export", "paper_mlp_field")
SUITE_METHODS = {
    "stylized": MAIN_METHODS,
    "clothed": MAIN_METHODS,
    # game-like test characters (data_gen.game: chibi, blocky, mech, low-poly, weapons), unseen kinds included
    "game": MAIN_METHODS,
    "ablation": ("ours", "ours_no_ttt", "ours_no_inverse", "ours_no_volume", "ours_no_edge", "ours_no_driving"),
    # ours_t_pose_rest: ours with the character's rest read as a T-pose (no rest estimate), as the paper does
    "real": MAIN_METHODS + ("ours_t_pose_rest",) + REAL_REFERENCES,
    "hippo": MAIN_METHODS,
    "stylized-hippo": MAIN_METHODS,
    # the animals' codes are already relative to the source's rest (retargeted rotations): no rest to undo
    "real-quadruped": MAIN_METHODS + ("gt_rig_by_code",),
}
#: the suites run with the quadruped models
QUADRUPED_SUITES = ("hippo", "stylized-hippo", "real-quadruped")
#: the suites a run can be limited to (``evaluate(suites=...)``, ``zpt eval --suites``): the ablation
#: comes with the stylized suite, the parts with every suite
RUNNABLE_SUITES = ("stylized", "clothed", "game", "real", *QUADRUPED_SUITES)

#: The paper's figures (Tables 1-4): PMD x100, ELS, part accuracy in %.
PAPER = {
    "stylized": {"ours": {"pmd": 5.06, "els": 0.88}, "SPT": {"pmd": 5.29, "els": 0.59},
                 "NBS": {"pmd": 7.04, "els": 0.66}},
    "clothed": {"ours": {"pmd": 0.99, "els": 0.89}, "SPT": {"pmd": 1.82, "els": 0.85},
                "NBS": {"pmd": 1.33, "els": 0.70}},
    "ablation (MGN)": {"ours": {"pmd": 0.99, "els": 0.89}, "ours_no_inverse": {"pmd": 1.26, "els": 0.88},
                       "ours_no_volume": {"pmd": 1.02, "els": 0.88}},
    "parts": {"ours": 86.9, "SPT": 75.6, "NBS": 67.8},
    "hippo": {"ours": {"pmd": 8.28, "els": 0.86}, "SPT": {"pmd": 10.28, "els": 0.28}},
}


@dataclass
class EvalProfile:
    stylized: int  # characters
    clothed: int
    poses: int  # held-out clip frames per character
    real_clips: int | None  # clips per real character (None: all)
    real_frames: int  # frames per clip
    hippo: int = 0  # hippo test bodies
    stylized_hippo: int = 0  # stylized hippo test characters
    real_humanoids: int | None = None  # the first this many of REAL_HUMANOIDS (None: all of them)
    game: int = 0  # game-like test characters


PROFILES = {"quick": EvalProfile(stylized=2, clothed=1, poses=2, real_clips=1, real_frames=2, hippo=1, stylized_hippo=1,
                                  real_humanoids=4, game=1),
            "full": EvalProfile(stylized=20, clothed=10, poses=8, real_clips=None, real_frames=4, hippo=10,
                                stylized_hippo=10, game=20)}


@dataclass
class Context:
    """What every pair is evaluated with: the shipped models, the no-inverse models (or None when
    they are not there), the skinning-transfer baseline built on the shipped driving body and the
    paper's plain MLP field (or None when its checkpoint is not there) with the shape decoder and
    training codes it reads codes from (None: the shipped decoder's)."""

    models: object
    no_inverse: object
    baseline: object
    paper_field: object = None
    paper_shape: tuple | None = None
    #: how ``ours`` (and its variants, the exported rig) read a character's rest: ``prepare``'s ``rest``
    #: (:data:`zpt_lib.pipeline.REST_CHOICES`; ``zpt eval --rest``)
    rest: str = "estimate"
    #: whether ours (and its variants, the exported rig) let the estimated rest choose the models:
    #: ``prepare``'s ``route`` (``zpt eval --route``)
    route: bool = False

    @classmethod
    def load(cls, folder=None, category: str = "human", rest: str = "estimate", route: bool = False) -> "Context":
        from zpt_lib.baselines import SkinningTransfer
        from zpt_lib.pipeline import DEFAULT_CHECKPOINTS, load_models
        from zpt_lib.pose import load_pose_field
        from zpt_lib.shape import load_shape

        models = load_models(folder or DEFAULT_CHECKPOINTS, category=category)
        no_inverse = None
        if category == "human" and (NO_INVERSE["folder"] / "pose_human.pt").is_file() and NO_INVERSE["shape"].is_file():
            no_inverse = load_models(NO_INVERSE["folder"], shape=NO_INVERSE["shape"])
        paper_path = Path(folder or DEFAULT_CHECKPOINTS) / f"pose_paper_mlp_{category}.pt"
        paper_field = load_pose_field(paper_path)[0] if paper_path.is_file() else None
        paper_shape_path = paper_path.with_name(PAPER_MLP_SHAPE.format(category=category))
        paper_shape = load_shape(paper_shape_path)[:2] if paper_field is not None and paper_shape_path.is_file() else None
        return cls(models, no_inverse, SkinningTransfer.from_subject(models.driving_body), paper_field, paper_shape,
                   rest, route)


def prepare_for(ctx: Context, character) -> dict:
    """The character prepared (shape code, parts, M's features) by each set of models there is:
    ``ours`` and, when its models are there, ``ours_no_inverse``; and when the paper's MLP reads
    another decoder's codes, that decoder's fit (a :class:`zpt_lib.shape.CharacterFit`) under
    ``paper_mlp_field``. With a rest reading other than the default's (``ctx.rest``), also the default's
    under ``ours_estimate``: what the references given poses relative to a rest read (``ours_rest_known``,
    the rig's joints), ``ours_t_pose_rest`` and the paper's field are posed from, so that only ours and
    its variants change. Done once per character."""
    from zpt_lib.pipeline import prepare
    from zpt_lib.shape import fit_character

    runs = {"ours": ctx.models, "ours_no_inverse": ctx.no_inverse}
    prepared = {name: prepare(character, models, rest=ctx.rest, route=ctx.route)
                for name, models in runs.items() if models is not None}
    if ctx.rest != "estimate":
        prepared["ours_estimate"] = prepare(character, ctx.models)
    if ctx.paper_shape is not None:
        decoder, codes = ctx.paper_shape
        prepared["paper_mlp_field"] = fit_character(decoder, character, init=codes)
    return prepared


def posed_by_methods(ctx: Context, character, codes, methods, prepared: dict | None = None,
                     undo_rest: bool = True) -> dict:
    """Every method's posed vertices (B, N, 3) of ``character`` (its rest mesh; no rig is read)
    for the pose codes (B, latent). ``prepared``: :func:`prepare_for`'s result, when already made.
    ``ours_no_inverse`` and ``paper_mlp_field`` are left out when their models are missing.
    The fields and the exported rig are given the poses relative to the character's estimated
    rest (:meth:`zpt_lib.pipeline.Prepared.pose_codes`; ``undo_rest=False``: the codes are so
    already), all but ``ours_t_pose_rest`` (its rest read as a T-pose, as the paper does) and
    ``skinning_transfer`` (the peer as it is: it binds the driving body's weights at a T-pose)."""
    import torch

    from zpt_lib.pipeline import models_of
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    prepared = prepare_for(ctx, character) if prepared is None else prepared
    absolute = np.asarray(codes, np.float32)
    prior = ctx.models.prior

    relative = {}  # per prepared model set, computed once (a short fit) for every method that needs it

    def field_codes(key):  # what a field is given for the absolute codes
        if key not in relative:
            relative[key] = prepared[key].pose_codes(absolute, prior) if undo_rest else absolute
        return relative[key]

    posed = {}
    for name in methods:
        if name == "do_nothing":
            posed[name] = np.broadcast_to(character.vertices, (len(absolute), *character.vertices.shape))
        elif name == "paper_mlp_field":
            if ctx.paper_field is not None:
                from zpt_lib.pose import deform

                code = prepared.get("paper_mlp_field", prepared["ours"]).code  # its own decoder's code
                posed[name] = deform(ctx.paper_field, character.vertices, code, field_codes(_estimated(prepared)))
        elif name in ("skinning_transfer", "rig_export"):
            with torch.no_grad():
                rotations = prior.decode(torch.as_tensor(absolute)).numpy()
            if name == "skinning_transfer":
                posed[name] = ctx.baseline.pose(character.vertices, rotations)
            else:
                from zpt_lib.rig_export import character_rig
                from zpt_lib.ttt import tuning_poses

                ours = prepared["ours"]
                if undo_rest:
                    rotations = ours.pose_rotations(rotations, prior)
                rig = character_rig(models_of(ours, ctx.models), ours.subject, ours.parts,
                                    tuning_poses(field_codes("ours")))
                posed[name] = rig.pose(rotations)
        else:
            key = {"ours_no_inverse": "ours_no_inverse", "ours_t_pose_rest": _estimated(prepared)}.get(name, "ours")
            if key not in prepared:
                continue
            models = models_of(prepared[key], ctx.no_inverse if key == "ours_no_inverse" else ctx.models)
            subject = prepared[key].subject
            codes = absolute if name == "ours_t_pose_rest" else field_codes(key)
            params = None
            if name != "ours_no_ttt":
                cfg = TTTConfig.for_category(models.category, **TTT_CHANGES[name])
                params, _ = fine_tune(models.field, subject, models.driving_body, codes, cfg)
            posed[name] = deform_with(models.field, subject, codes, params)
    return posed


def _estimated(prepared: dict) -> str:
    """Which of :func:`prepare_for`'s results holds the character as the default reads it (its rest
    estimated, the mesh as it rests)."""
    return "ours_estimate" if "ours_estimate" in prepared else "ours"


def predicted_parts(ctx: Context, character, prepared: dict | None = None) -> dict:
    """The part per vertex predicted by each shape module there is (``ours``, ``ours_no_inverse``);
    where ours may be read off the fitted skeleton (a default other than the decoder's,
    :data:`zpt_lib.pipeline.DEFAULT_PARTS`), the decoder's alone too (``ours_decoder``: what the bones
    changed), on every character the skeleton was read for."""
    from zpt_lib.pipeline import DEFAULT_PARTS, decoder_part_probabilities

    prepared = prepare_for(ctx, character) if prepared is None else prepared
    found = {name: prepared[name].parts for name in ("ours", "ours_no_inverse") if name in prepared}
    if DEFAULT_PARTS != "decoder" and prepared["ours"].joint_fit is not None:
        found["ours_decoder"] = decoder_part_probabilities(prepared["ours"].subject, ctx.models).argmax(1)
    return found


def score(posed: dict, truth, faces) -> dict:
    """PMD and ELS per method, over the pairs of one character."""
    from zpt_lib.metrics import els, pmd

    return {name: {"pmd": pmd(p, truth), "els": els(p, truth, faces)} for name, p in posed.items()}


# ---------------------------------------------------------------------------------------------
# The suites' characters and poses
# ---------------------------------------------------------------------------------------------

def evaluation_characters(kind: str, count: int) -> list:
    """The first ``count`` characters of a test pool (never seen in training): ``stylized``,
    ``clothed``, ``game``, ``hippo`` (the hippo test bodies) or ``stylized-hippo``."""
    from data_gen import clothed, game, quadrupeds, stylized, stylized_quadrupeds

    if kind == "stylized":
        return [stylized.make_stylized(stylized.sample_recipe(s, "test")) for s in stylized.pool_seeds("test", count)]
    if kind == "hippo":
        return [quadrupeds.make_quadruped(quadrupeds.sample_quadruped_params(s, "test"), f"hippo_{s}")
                for s in quadrupeds.quadruped_pool_seeds("test", count)]
    if kind == "game":
        return [game.make_game(game.sample_game_recipe(s, "test")) for s in game.pool_seeds("test", count)]
    if kind == "stylized-hippo":
        return [stylized_quadrupeds.make_stylized_quadruped(stylized_quadrupeds.sample_quadruped_recipe(s, "test"))
                for s in stylized_quadrupeds.quadruped_recipe_seeds("test", count)]
    return [clothed.make_clothed(clothed.sample_clothed_recipe(seed))
            for seed in clothed.clothed_pool_seeds("test", count)]


def evaluation_poses(count: int, salt: int, category: str = "human") -> np.ndarray:
    """``count`` frames (count, J, 3, 3) of the held-out motion clips of ``category`` (one test
    clip per motion), drawn for one character (``salt``): different characters see different frames."""
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.train import held_out_clip_poses

    frames = held_out_clip_poses(1, category)
    pick = np.random.default_rng([salt, 7]).choice(len(frames), count, replace=False)
    return euler_to_rotmat(frames[np.sort(pick)]).float().numpy()


def real_characters(names=REAL_HUMANOIDS, category: str = "human") -> list:
    """The rigged realdata characters there are (humanoids, or ``category="quadruped"`` animals),
    with GT parts from their skin weights merged by bone name. A rig whose bone names say nothing
    (a robot's ``Leg1.L``, a mech's ``Body``: the name tables do not find its limbs) gets no GT
    parts (``parts`` None): its pairs are scored, its part accuracy is not."""
    from zpt_lib.io import load_character

    out = []
    for name in names:
        if (REALDATA / name).is_file():
            c = load_character(REALDATA / name, category=category)
            c.parts = rig_parts(c, category)
            out.append(c)
    return out


def rig_parts(character, category: str = "human"):
    """A rigged character's GT parts: its skin weights merged into our parts by bone name; None where it
    has no skin weights or its rig's bone names do not tell the limbs apart."""
    from zpt_lib import parts as P
    from zpt_lib.retarget import HUMAN_SKELETON, QUADRUPED_SKELETON, UnmappedJointsError, match_joints

    table, part_names = ((P.QUADRUPED_RIG_BONE_TO_PART, P.QUADRUPED_PART_NAMES) if category == "quadruped"
                         else (P.OTHER_RIG_BONE_TO_PART, P.PART_NAMES))
    if character.skin_weights is None:
        return None
    try:
        match_joints(character.joint_names, character.name,
                     QUADRUPED_SKELETON if category == "quadruped" else HUMAN_SKELETON)
    except UnmappedJointsError:
        return None
    bone_to_part = P.rig_bone_to_part(character.joint_names, character.joint_parents, table)
    return P.parts_from_weights(character.skin_weights, character.joint_names, bone_to_part, part_names)


def _yaw(left: np.ndarray) -> float:
    """The heading (about +y) of a left-right hip vector."""
    return float(np.arctan2(left[2], left[0]))


def real_frames(character, clip: str, times, prior, source=None):
    """For a rigged glTF character: the GT posed vertices (T, N, 3) at ``times`` of ``clip``, in
    its normalised frame, root travel and heading removed; and the pose codes (T, latent).

    ``source``: another rig (a :class:`zpt_lib.io.GltfRig` with the same joint names) whose clip
    poses the character, its joint rotations copied by name (a cross-character pair); the codes
    then come from the source's motion. The codes are what ``zpt transfer`` makes of the clip
    (:func:`zpt_lib.retarget.code_from_motion`: each mapped bone's turn from the rig's own rest, the
    limbs aimed where the rig aims them), for humans and animals alike. The paper fits its Mixamo
    targets to joint positions instead; across skeleton conventions that is ill-posed (a rig's
    collar bones rest up to 40 degrees from ours, so the code must bend the shoulders to match them),
    and on the validation clips it follows the bones less closely too (``pose_code_fit.json``)."""
    from zpt_lib.retarget import code_from_motion, map_source_joints, motion_from_gltf, skeleton_for

    rig, transform = character.meta["rig"], character.transform
    skeleton = skeleton_for(prior.config.joint_names)
    # the rig read as zpt reads any pose source: by its structure, names as hints (a robot's Leg1.L is a thigh)
    mapping = map_source_joints(motion_from_gltf(rig, clip, np.asarray(times[:1])), skeleton).mapping
    hips = mapping[skeleton.axis_pair[0]]
    left, right = (mapping[j] for j in skeleton.left_pair)
    rest = transform.to_normalised(rig.rest_joint_positions())
    truths = []
    for t in times:
        verts = transform.to_normalised(rig.posed_vertices(clip, t, source)).astype(np.float64)
        j = transform.to_normalised(rig.joint_positions(clip, t, source))
        # turn about +y so that the hips face as in the rest pose, then put them back at rest
        turn = turn_about_y(_yaw(j[left] - j[right]) - _yaw(rest[left] - rest[right]))
        truths.append((verts - j[hips]) @ turn.T + rest[hips])
    codes = code_from_motion(prior, motion_from_gltf(source or rig, clip, np.asarray(times)))[0]
    return np.stack(truths).astype(np.float32), codes


def pose_code_error_degrees(prior, codes, bones, directions) -> np.ndarray:
    """Per frame (T,), the mean angle between the bones of the decoded codes (T, latent) and the
    bone directions (T, bones, 3) they were fitted to: the pose code's own loss, before any
    character is posed."""
    from zpt_lib.retarget import direction_error_degrees

    return direction_error_degrees(prior, codes, bones, directions).mean(1)


def rig_rest_targets(character, prior):
    """The character's own rig at rest as :class:`zpt_lib.retarget.BoneTargets` (one frame, our
    frame and skeleton, the rig read by its structure): what :func:`gt_rig_posed` and
    :func:`rest_relative_codes` read."""
    from zpt_lib.retarget import bone_targets, map_source_joints, motion_at_rest, skeleton_for

    rig = character.meta["rig"]
    mapping = map_source_joints(motion_at_rest(rig), skeleton_for(prior.config.joint_names)).mapping
    return bone_targets(prior, rig.rest_joint_positions()[None], mapping=mapping)


def real_reference_targets(character, clip: str, times, prior, source=None):
    """For a real pair: the character's own rig at rest (:func:`rig_rest_targets`), and the ``(bones,
    directions (T, bones, 3))`` the pair's codes were fitted to (the retargeted clip frames, as
    :func:`real_frames` makes them)."""
    from zpt_lib.retarget import motion_from_gltf, retarget_rotations

    cfg = prior.config
    fitted = retarget_rotations(motion_from_gltf(source or character.meta["rig"], clip, np.asarray(times)),
                                cfg.joint_names, cfg.parents, np.asarray(cfg.mean_rest_joints))
    return rig_rest_targets(character, prior), (fitted.bones, fitted.directions)


def rig_arm_degrees(targets) -> float:
    """How far the rig's upper arms hang below horizontal at rest (``targets``, as
    :func:`rig_rest_targets`), the mean of the two, within what may be told
    (:data:`zpt_lib.rest.TOLD_ARMS`): what a user who knows the rig would pass to ``--rest-arms``. A rig
    with no arms read onto ours (a ball on two legs) has none to tell: 0, our T-pose's."""
    from zpt_lib.rest import TOLD_ARMS
    from zpt_lib.retarget import below_horizontal_degrees

    rows = [k for k, (joint, _) in enumerate(targets.bones) if joint in ("LeftArm", "RightArm")]
    if not rows:
        return 0.0
    angle = np.mean([below_horizontal_degrees(0.0, targets.directions[0][k]) for k in rows])
    return float(np.clip(angle, *TOLD_ARMS))


def gt_rig_by_code(character, codes, prior, targets, rest_known: bool = False) -> np.ndarray:
    """The character's own rig (joints and skin weights) posed by the codes' decoded rotations
    (T, N, 3, the normalised frame, as :func:`real_frames`' GT): the best a method that is handed
    the pose code could do, its joints and weights perfect. ``rest_known=False`` takes the rig's
    rest as our T-pose, as the pose field does; ``True`` turns each limb from the rig's rest
    direction instead (twist as decoded), so the gap between the two is what a rest pose that is
    not a T-pose costs. See :func:`gt_rig_posed`."""
    import torch

    with torch.no_grad():
        rotations = prior.decode(torch.as_tensor(np.asarray(codes, np.float32))).double()
    return gt_rig_posed(character, rotations, prior, targets, rest_known)


def gt_rig_posed(character, rotations, prior, targets, rest_known: bool = False, with_joints: bool = False):
    """The character's own rig posed by our skeleton's local rotations (T, J, 3, 3), in the frame
    of ``targets`` (:func:`rig_rest_targets`). The rig's bones are read onto our skeleton
    (``targets.mapping``; a bone our skeleton lacks moves with its nearest mapped ancestor, a joint
    the rig lacks sits on its parent); linear blend skinning with the rig's own weights.
    ``with_joints``: also our skeleton's joints so posed (T, J, 3), in the same frame."""
    import torch

    from zpt_lib.skeleton import lbs

    rig, names, parents = character.meta["rig"], prior.config.joint_names, prior.config.parents
    index = {n: i for i, n in enumerate(names)}
    to_ours = targets.frames[0]  # the file frame -> ours (x left, y up, z forward), as at rest
    positions = rig.rest_joint_positions() @ to_ours.T
    owner = {r: index[j] for j, r in targets.mapping.items()}
    weights = np.zeros((character.n_vertices, len(names)))
    for r in range(len(rig.joint_names)):
        up = r
        while up not in owner and rig.joint_parents[up] >= 0:
            up = rig.joint_parents[up]
        weights[:, owner.get(up, 0)] += character.skin_weights[:, r]
    joints = on_our_skeleton(positions, prior, targets)
    rotations = torch.as_tensor(rotations, dtype=torch.float64)
    if rest_known:
        rotations = _from_rig_rest(rotations, prior, targets)
    rest = character.vertices_in_file_frame().astype(np.float64) @ to_ours.T
    posed, posed_joints = lbs(rest, weights, rotations, joints, parents)
    vertices = np.stack([character.transform.to_normalised(v @ to_ours) for v in posed.numpy()])
    if not with_joints:
        return vertices
    return vertices, np.stack([character.transform.to_normalised(j @ to_ours) for j in posed_joints.numpy()])


def on_our_skeleton(rig_positions, prior, targets) -> np.ndarray:
    """A rig's joint positions (its joints, 3) read onto our skeleton (J, 3), float64: each of our
    joints at the rig joint it maps to (``targets.mapping``), one the rig lacks on its parent."""
    names, parents = prior.config.joint_names, prior.config.parents
    joints = np.zeros((len(names), 3))
    for j, n in enumerate(names):  # parents first
        joints[j] = rig_positions[targets.mapping[n]] if n in targets.mapping else joints[max(parents[j], 0)]
    return joints


def rig_joints(character, prior, targets=None) -> np.ndarray:
    """A rigged character's own joints on our skeleton (J, 3), at its rest, in its normalised frame
    (where the pose field's joints are): what no method is given, to measure theirs against."""
    targets = rig_rest_targets(character, prior) if targets is None else targets
    positions = character.transform.to_normalised(character.meta["rig"].rest_joint_positions())
    return on_our_skeleton(positions, prior, targets).astype(np.float32)


def rest_relative_codes(prior, codes, targets) -> np.ndarray:
    """Codes (T, latent) of the codes' poses taken relative to the rig's rest (``targets``, as
    :func:`rig_rest_targets`): each bone's rotation from where the rig rests, not from our T-pose,
    so that a field which moves the rest mesh as if it were a T-pose puts the bones where the
    codes do (:func:`zpt_lib.rest.codes_relative_to_rest`)."""
    from zpt_lib.rest import codes_relative_to_rest

    return codes_relative_to_rest(prior, codes, targets.bones, targets.directions[0])


def _from_rig_rest(rotations, prior, targets):
    """``rotations`` (T, J, 3, 3) taken relative to the rig's known rest (``targets``, as
    :func:`rig_rest_targets`): :func:`zpt_lib.rest.relative_to_rest`. The limbs whose rest is a pose
    are the bones whose rest the codes of :func:`real_frames` aim absolutely; the spine, collars,
    neck, hands and feet are already read as turns from the rig's own rest."""
    from zpt_lib.rest import relative_to_rest

    return relative_to_rest(rotations, prior, targets.bones, targets.directions[0])


def without_rig(character):
    """The same mesh as a new, unrigged character (what the method is given)."""
    from zpt_lib.character import Character

    return Character(character.vertices, character.faces, name=character.name, transform=character.transform)


# ---------------------------------------------------------------------------------------------
# Running the suites
# ---------------------------------------------------------------------------------------------

def _part_accuracy(parts: dict, truth) -> dict:
    from zpt_lib.metrics import part_accuracy

    return {name: part_accuracy(p, truth) for name, p in parts.items()}


def quadruped_context(folder=None):
    """The quadruped models' :class:`Context`, or None when their checkpoints are not there."""
    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS

    folder = Path(folder or DEFAULT_CHECKPOINTS)
    needed = ("shape_quadruped.pt", "pose_quadruped.pt", "driving_body_quadruped.npz")
    return Context.load(folder, "quadruped") if all((folder / n).is_file() for n in needed) else None


def real_suite(models) -> list:
    """:data:`REAL_HUMANOIDS` less any real character the models' shape decoder was trained on
    (``zpt train shape --real-characters``): a character seen in training is no test of it."""
    seen = {name.removeprefix("realdata/") for name in models.shape_training if name.startswith("realdata/")}
    return [name for name in REAL_HUMANOIDS if name not in seen]


def _real_cases(prof: EvalProfile, ctx: Context, quad: Context | None, chosen=RUNNABLE_SUITES) -> list:
    """(suite, character, context, clips, source rig or None) of every realdata character there is,
    of the ``chosen`` suites."""
    cases = [("real", c, ctx, list(c.meta.get("clips", []))[:prof.real_clips], None)
             for c in real_characters(real_suite(ctx.models)[:prof.real_humanoids])] if "real" in chosen else []
    if quad is not None and "real-quadruped" in chosen:
        animals = {name: real_characters([name], "quadruped") for name in REAL_QUADRUPEDS}  # each file read once
        for name, source_name in REAL_QUADRUPEDS.items():
            found, source = animals[name], animals[source_name] if source_name else animals[name]
            if found and source:
                rig = source[0].meta["rig"] if source_name else None
                cases.append(("real-quadruped", found[0], quad, list(source[0].meta.get("clips", []))[:prof.real_clips], rig))
    return cases


def real_clip_row(suite: str, character, ctx: Context, clip: str, source, frames: int, prepared: dict,
                  methods=None) -> dict:
    """One row of a real suite: ``frames`` frames inside ``clip`` (``source``'s clip when given),
    every method of the suite (or ``methods``) scored against the file's own skinning; and where
    the error comes from: the pose code's own error in degrees, and the references made with the
    character's own rig (:data:`RIG_REFERENCES`, and ``ours_rest_known``: ours given the pose
    relative to the rig's rest, :func:`rest_relative_codes`; ``ours_arms_told``: ours with the rig's
    upper-arm angle told, :func:`rig_arm_degrees`)."""
    prior = ctx.models.prior
    bare = without_rig(character)
    duration = (source or character.meta["rig"]).clip_duration(clip)
    times = np.linspace(0, duration, frames + 2)[1:-1]  # inside the clip
    truth, codes = real_frames(character, clip, times, prior, source)
    methods = SUITE_METHODS[suite] if methods is None else methods
    posed = posed_by_methods(ctx, bare, codes, [m for m in methods if m not in (*REAL_REFERENCES, JOINT_REFERENCE)],
                             prepared)
    targets, fitted = real_reference_targets(character, clip, times, prior, source)
    row = {"pose_code_error_degrees": float(pose_code_error_degrees(prior, codes, *fitted).mean())}
    posed.update({m: gt_rig_by_code(character, codes, prior, targets, m.endswith("rest_known"))
                  for m in RIG_REFERENCES if m in methods})
    if {"ours_rest_known", JOINT_REFERENCE} & set(methods):
        relative = rest_relative_codes(prior, codes, targets)
    as_it_rests = {"ours": prepared[_estimated(prepared)]}  # the references' poses are relative to the mesh's rest
    if "ours_rest_known" in methods:
        posed["ours_rest_known"] = posed_by_methods(ctx, bare, relative, ("ours",), as_it_rests,
                                                    undo_rest=False)["ours"]
    if "ours_arms_told" in methods:
        from zpt_lib.pipeline import prepare

        if "ours_arms_told" not in prepared:  # once per character: ``prepared`` is the character's, for every clip
            prepared["ours_arms_told"] = prepare(bare, ctx.models, rest_arms=rig_arm_degrees(targets), route=ctx.route)
        posed["ours_arms_told"] = posed_by_methods(ctx, bare, codes, ("ours",),
                                                   {"ours": prepared["ours_arms_told"]})["ours"]
    if JOINT_REFERENCE in methods:
        posed[JOINT_REFERENCE] = posed_by_methods(ctx, bare, relative, ("ours",),
                                                  with_rig_joints(as_it_rests, character, prior, targets),
                                                  undo_rest=False)["ours"]
    name = character.name + (f" <- {Path(source.path).stem}" if source is not None else "")
    return {"character": name, "clip": clip, "pairs": len(codes), **score(posed, truth, character.faces), **row}


def with_rig_joints(prepared: dict, character, prior, targets) -> dict:
    """:func:`prepare_for`'s ``ours`` with the character's own rig's joints (:func:`rig_joints`) in
    place of the fitted ones: what no method is given."""
    from dataclasses import replace

    import torch

    ours = prepared["ours"]
    joints = torch.as_tensor(rig_joints(character, prior, targets))[None]
    return {"ours": replace(ours, subject=replace(ours.subject, joints=joints))}


def code_fingerprint(folder=None) -> str:
    """A hash of what an evaluation's numbers depend on: the library's and the generators' source,
    the shipped models in ``folder`` and the real characters' files (their contents), so that rows
    logged by a run of other code, models or data are never resumed."""
    import hashlib

    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS

    digest = hashlib.sha1()
    sources = sorted((REPO_ROOT / "zpt_lib").rglob("*.py")) + sorted((REPO_ROOT / "data_gen").rglob("*.py"))
    models = sorted(p for p in Path(folder or DEFAULT_CHECKPOINTS).rglob("*") if p.suffix in (".pt", ".npz"))
    real = sorted(p for p in REALDATA.rglob("*") if p.is_file())
    for path in sources + models + real:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


class RowLog:
    """The rows of an evaluation, one case per line (JSON lines), written as each case ends: a run
    stopped part way (a session's end, a crash) goes on where it stopped with ``resume=True``. The
    first line says which code, models and profile wrote the rows; a log of other ones is started
    afresh. ``path`` None: no log."""

    def __init__(self, path, profile_name: str, folder=None, resume: bool = False, rest: str = "estimate",
                 route: bool = False):
        import json

        from zpt_lib.io import atomic_path
        from zpt_lib.records import machine

        self.path, self.done, self.machine = (Path(path) if path else None), {}, machine()
        if self.path is None:
            return
        header = {"profile": profile_name, "fingerprint": code_fingerprint(folder)}
        if rest != "estimate":  # rows of another rest reading are other rows (the default's header as it was)
            header["rest"] = rest
        if route:
            header["route"] = True
        lines = self.path.read_text().splitlines() if resume and self.path.is_file() else []
        if lines and _json_or_none(lines[0]) == header:
            entries = [_json_or_none(line) for line in lines[1:]]
            self.done = {entry["case"]: entry for entry in entries if entry is not None}  # a cut-off line: dropped
        elif lines:
            print(f"{self.path}: written by other code, models or profile; the evaluation starts afresh")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.path) as tmp:  # the log as resumed, without a line a stopped run cut off
            Path(tmp).write_text("".join(json.dumps(e) + "\n" for e in [header, *self.done.values()]))

    def machines(self) -> list:
        """The machines that computed the rows (more than one when a run was resumed elsewhere)."""
        return sorted({entry["machine"] for entry in self.done.values()})

    def case(self, key: str, compute) -> dict:
        """{suite: [rows]} of case ``key``: from the log, or ``compute()`` and logged."""
        import json

        if key not in self.done:
            entry = {"case": key, "machine": self.machine, "rows": compute()}
            if self.path is not None:
                with open(self.path, "a") as fh:  # one whole line per case: a cut-off last line is dropped
                    fh.write(json.dumps(entry, default=float) + "\n")
                entry = json.loads(json.dumps(entry, default=float))  # as a resumed run would read it
            self.done[key] = entry
        return self.done[key]["rows"]


def _json_or_none(line: str):
    import json

    try:
        return json.loads(line)
    except json.JSONDecodeError:
        return None


def evaluate(profile_name: str = "quick", folder=None, progress: bool = True, log=None,
             resume: bool = False, suites=None, rest: str = "estimate", route: bool = False) -> dict:
    """Run every suite of the profile (``suites``: only those of :data:`RUNNABLE_SUITES`); returns
    the report's metrics (see :func:`write_report`). The quadruped suites run when the quadruped
    checkpoints are in ``folder``. ``log``: a :class:`RowLog` path that every case's rows are
    written to as it ends; ``resume``: go on from the cases it already holds (the same code, models
    and profile only). ``rest``: how ours reads a character's rest (:attr:`Context.rest`); ``route``:
    whether that rest chooses the models (:attr:`Context.route`)."""
    from tqdm.auto import tqdm

    chosen = set(RUNNABLE_SUITES if suites is None else suites)
    if chosen - set(RUNNABLE_SUITES):
        raise ValueError(f"unknown suite(s) {', '.join(sorted(chosen - set(RUNNABLE_SUITES)))}: "
                         f"choose among {', '.join(RUNNABLE_SUITES)}")
    prof = PROFILES[profile_name]
    ctx = Context.load(folder, rest=rest, route=route)
    quad = quadruped_context(folder) if chosen & set(QUADRUPED_SUITES) else None
    rows = {suite: [] for suite in (*SUITE_METHODS, "parts")}
    row_log = RowLog(log, profile_name, folder, resume, rest, route)

    def add(found: dict):
        for suite, suite_rows in found.items():
            rows[suite].extend(suite_rows)
    # the generated suites in a fixed order: a character's salt (which frames it sees) is its place in it,
    # whichever suites run
    order = [("stylized", prof.stylized, ctx), ("clothed", prof.clothed, ctx), ("hippo", prof.hippo, quad),
             ("stylized-hippo", prof.stylized_hippo, quad), ("game", prof.game, ctx)]
    generated, start = [], 0
    for suite, count, c in order:
        if suite in chosen and c is not None:
            generated += [(suite, character, c, start + k) for k, character in enumerate(evaluation_characters(suite, count))]
        start += count
    real = _real_cases(prof, ctx, quad, chosen)
    total = len(generated) + sum(1 + len(clips) for _, _, _, clips, _ in real)
    with tqdm(total=total, desc="evaluating", unit="case", disable=not progress) as bar:
        for suite, character, c, salt in generated:
            add(row_log.case(f"{suite}/{character.name}",
                             lambda: _generated_case_rows(suite, character, c, prof.poses, salt=salt)))
            bar.update()
        for suite, character, c, clips, source in real:
            bare, prepared = without_rig(character), {}

            def ready():  # prepared once per character, and only when a case of it is not in the log
                if not prepared:
                    prepared.update(prepare_for(c, bare))
                return prepared
            for clip in clips:
                add(row_log.case(f"{suite}/{character.name}/{clip}", lambda: {suite: [real_clip_row(
                    suite, character, c, clip, source, prof.real_frames, ready())]}))
                bar.update()
            if character.parts is not None:
                add(row_log.case(f"{suite}/{character.name}/parts", lambda: {"parts": [{
                    "suite": suite, "character": character.name,
                    **_part_accuracy(predicted_parts(c, bare, ready()), character.parts)}]}))
            bar.update()
    metrics = summarise(rows, profile_name, ctx)
    if row_log.path is not None and len(row_log.machines()) > 1:
        metrics["machines"] = row_log.machines()  # a run resumed on another machine: its rows came from each
    return metrics


def _generated_case_rows(suite: str, character, c: Context, poses: int, salt: int) -> dict:
    """{suite: [row]} of one generated character: every method of its suites (the stylized
    characters also make the ablation suite's rows) on ``poses`` held-out poses, and its parts."""
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    rotations = evaluation_poses(poses, salt=salt, category=c.models.category)
    codes = encode(c.models.prior, rotations)
    bare = without_rig(character)
    prepared = prepare_for(c, bare)
    suites = (suite, "ablation") if suite == "stylized" else (suite,)
    methods = tuple(dict.fromkeys(m for s in suites for m in SUITE_METHODS[s]))
    scores = score(posed_by_methods(c, bare, codes, methods, prepared),
                   pose_character(character, rotations), character.faces)
    found = {s: [{"character": character.name, "pairs": len(codes),
                  **{m: scores[m] for m in SUITE_METHODS[s] if m in scores}}] for s in suites}
    found["parts"] = [{"suite": suite, "character": character.name,
                       **_part_accuracy(predicted_parts(c, bare, prepared), character.parts)}]
    return found


def per_character(rows: list, method: str, key: str) -> dict:
    """{character: mean of ``key`` over its rows} for ``method``: the unit every interval is drawn
    over. A real character's clips, and the pairs another rig drives it by (``"X <- Y"``), are one
    character: they share its mesh, its fit and its parts."""
    values = {}
    for r in rows:
        if method in r:
            values.setdefault(r["character"].split(" <- ")[0], []).append((r[method][key], r["pairs"]))
    return {name: float(np.average([v for v, _ in vs], weights=[w for _, w in vs])) for name, vs in values.items()}


def pairs_per_character(rows: list) -> dict:
    """{character: its number of pairs}, characters as :func:`per_character` counts them."""
    out = {}
    for r in rows:
        name = r["character"].split(" <- ")[0]
        out[name] = out.get(name, 0) + r["pairs"]
    return out


def paired(rows: list, method: str, other: str, key: str, factor: float = 1.0) -> dict | None:
    """``method - factor x other`` per character (the same characters for both), with its bootstrap
    interval and the share of characters where ``method`` comes out lower; None without pairs."""
    from zpt_lib.metrics import paired_difference

    a, b = per_character(rows, method, key), per_character(rows, other, key)
    names = sorted(set(a) & set(b))
    if not names:
        return None
    out = paired_difference([a[n] for n in names], [factor * b[n] for n in names])
    out["lower_share"] = float(np.mean([a[n] < factor * b[n] for n in names]))
    out["characters"] = len(names)
    return out


def pose_code_error_summary(rows: list) -> dict:
    """The pose code's own error (degrees) of a real suite's rows: the mean over characters (each the
    pair-weighted mean of its rows), its 95% bootstrap interval, and per character."""
    from zpt_lib.metrics import bootstrap_interval

    errors = [{**r, "code": {"error": r["pose_code_error_degrees"]}} for r in rows if "pose_code_error_degrees" in r]
    means = per_character(errors, "code", "error")  # the error as per_character reads a method's value
    values = list(means.values())
    return {"mean": float(np.mean(values)), "interval": list(bootstrap_interval(values)), "per_character": means}


def summarise(rows: dict, profile_name: str, ctx: Context) -> dict:
    """Per suite and method: PMD, ELS and pairs (pair-weighted means over the rows), each with a 95%
    bootstrap interval over characters; per suite, ours against every other method per character
    (paired differences); part accuracy per suite; the goals, met only where the interval says so."""
    from zpt_lib.metrics import bootstrap_interval

    metrics = {"profile": profile_name, "suites": {}, "comparisons": {}, "per_character": rows, "paper": PAPER,
               "no_inverse_models": ctx.no_inverse is not None}
    for suite in SUITE_METHODS:
        table, versus = {}, {}
        for method in SUITE_METHODS[suite]:
            hits = [r for r in rows[suite] if method in r]
            if not hits:
                continue
            pairs = np.array([r["pairs"] for r in hits], float)
            table[method] = {k: float(np.average([r[method][k] for r in hits], weights=pairs)) for k in ("pmd", "els")}
            weights = pairs_per_character(hits)
            for k in ("pmd", "els"):
                means = per_character(hits, method, k)  # the interval of the pair-weighted mean, over characters
                table[method][f"{k}_interval"] = list(bootstrap_interval(list(means.values()),
                                                                         weights=[weights[n] for n in means]))
            table[method]["pairs"] = int(pairs.sum())
            table[method]["characters"] = len(weights)
            if method != "ours" and "ours" in table:
                versus[method] = {k: paired(rows[suite], "ours", method, k) for k in ("pmd", "els")}
        metrics["suites"][suite] = table
        metrics["comparisons"][suite] = versus
        if {"ours_no_ttt", "paper_mlp_field"} <= set(table):  # the two fields alone, per character
            metrics.setdefault("field_comparisons", {})[suite] = {
                k: paired(rows[suite], "ours_no_ttt", "paper_mlp_field", k) for k in ("pmd", "els")}
    for suite in SUITE_METHODS:
        if any("pose_code_error_degrees" in r for r in rows[suite]):
            metrics.setdefault("pose_code_error_degrees", {})[suite] = pose_code_error_summary(rows[suite])
    parts = {}
    for suite in ("stylized", "clothed", "game", "real", *QUADRUPED_SUITES):
        hits = [r for r in rows["parts"] if r["suite"] == suite]
        parts[suite] = {m: float(np.mean([r[m] for r in hits])) for m in ("ours", "ours_no_inverse", "ours_decoder")
                        if hits and all(m in r for r in hits)}
        if "ours" in parts[suite]:
            parts[suite]["ours_interval"] = list(bootstrap_interval([r["ours"] for r in hits]))
        if not parts[suite]:
            del parts[suite]
    metrics["suites"]["parts"] = parts
    metrics["goals"] = goals(metrics["suites"], rows)
    return metrics


#: Where the generated suites stood before the honest protocol (eval.json at d96b3cf): the real-characters
#: issue asks them to stay within 1.2 x of these.
BEFORE_HONEST_PROTOCOL = {"stylized": 2.22, "clothed": 1.77, "hippo": 2.50}


def goals(suites: dict, rows: dict) -> list:
    """The goals, each with our value, its 95% interval and whether it is met. A goal is met only
    when the whole interval is on the right side of its target: a tie, or a mean that is ahead by
    less than the noise, is not met. ``short_by``: how far the mean is from the target (0 when met)."""
    out = []

    def goal(what, value, interval, target, higher, met=None):
        if value is None or interval is None:
            return
        met = (interval[0] >= target if higher else interval[1] <= target) if met is None else met
        out.append({"goal": what, "target": target, "value": value, "interval": list(interval), "met": bool(met),
                    "short_by": 0.0 if met else max(0.0, target - value if higher else value - target)})

    def level(suite, method, key):
        row = suites.get(suite, {}).get(method, {})
        return row.get(key), row.get(f"{key}_interval")

    def versus(suite, method, other, key, factor=1.0, what=None):
        """A paired goal: ``method`` lower than ``factor x other`` (PMD), or higher (ELS)."""
        d = paired(rows.get(suite, []), method, other, key, factor)
        if d is not None:
            goal(what, d["mean"], d["interval"], 0.0, key == "els")

    def paper(suite, key, target):
        goal(f"{suite} {key.upper()} {'>=' if key == 'els' else '<='} {target} (the paper's)", *level(suite, "ours", key),
             target, key == "els")

    for suite, pmd_, els_ in (("stylized", 5.06, 0.88), ("clothed", 0.99, 0.89), ("hippo", 8.28, 0.86)):
        paper(suite, "pmd", pmd_)
        paper(suite, "els", els_)
    parts = suites.get("parts", {})
    if "ours" in parts.get("stylized", {}):
        goal("stylized part accuracy >= 86.9% (the paper's)", parts["stylized"]["ours"], parts["stylized"]["ours_interval"],
             86.9, True)
    for suite, before in BEFORE_HONEST_PROTOCOL.items():
        goal(f"{suite} PMD <= 1.2 x {before} (before the honest protocol)", *level(suite, "ours", "pmd"), 1.2 * before,
             False)
    for suite in ("stylized", "hippo"):
        for key in ("pmd", "els"):
            versus(suite, "ours", "skinning_transfer", key, what=f"{suite} {key.upper()}: ours better than skinning transfer")
    # the real characters (the real-characters issue)
    versus("real", "ours", "do_nothing", "pmd", 0.5, "real PMD: ours <= 0.5 x do-nothing")
    versus("real", "ours", "skinning_transfer", "pmd", 0.8, "real PMD: ours <= 0.8 x skinning transfer")
    goal("real ELS >= 0.90", *level("real", "ours", "els"), 0.90, True)
    d = paired(rows.get("real", []), "ours", "skinning_transfer", "pmd")
    if d is not None:
        goal("real: ours better than skinning transfer on >= 80% of the characters (share)", d["lower_share"],
             (d["lower_share"],) * 2, 0.8, True)
    versus("real-quadruped", "ours", "do_nothing", "pmd", 0.5, "real-quadruped PMD: ours <= 0.5 x do-nothing")
    versus("real", "ours", "ours_t_pose_rest", "pmd", what="real PMD: the rest estimate helps (ours < ours_t_pose_rest)")
    for suite in ("real", "real-quadruped"):
        versus(suite, "ours", "ours_no_ttt", "pmd", what=f"{suite} PMD: test-time training helps")
        d = paired(rows.get(suite, []), "ours", "ours_no_ttt", "els")
        if d is not None:  # "does not fall": not measurably lower
            goal(f"{suite} ELS: test-time training does not lower it", d["mean"], d["interval"], 0.0, True,
                 met=d["interval"][1] >= 0)
    if "ours" in parts.get("real", {}):
        goal("real part accuracy >= 75%", parts["real"]["ours"], parts["real"]["ours_interval"], 75.0, True)
    # the rig (the rig-export issue)
    for suite in ("real", "real-quadruped"):
        versus(suite, "rig_export", "ours", "pmd", 1.1, f"{suite} PMD: rig_export within 1.1 x ours")
    for suite in SUITE_METHODS:
        versus(suite, "rig_export", "skinning_transfer", "pmd", what=f"{suite} PMD: rig_export better than skinning transfer")
    for method in SUITE_METHODS["ablation"][1:]:
        for key in ("pmd", "els"):
            versus("ablation", "ours", method, key, what=f"ablation {key.upper()}: ours better than {method}")
    return out


# ---------------------------------------------------------------------------------------------
# The report: JSON, Markdown, a picture
# ---------------------------------------------------------------------------------------------

def markdown(metrics: dict, record: dict) -> str:
    """The report as Markdown: one table per suite, ours beside the paper, the goals."""
    suites, paper = metrics["suites"], metrics["paper"]
    lines = [f"# Evaluation report ({metrics['profile']} profile)", "",
             f"`{record['command']}` on commit `{record['commit']}`, {record['machine']}, {record['date']}.",
             "PMD x100 (cm on a 1 m character), ELS in [0, 1]; every method on the same pairs; "
             "the do-nothing row is the rest mesh returned unchanged.", ""]
    if metrics.get("machines"):  # a resumed run: some cases were computed on another machine
        lines[-1:-1] = ["A resumed run: its cases were computed on " + " and ".join(metrics["machines"]) +
                        " (the rows of each case on one machine)."]
    for suite in SUITE_METHODS:
        table = suites.get(suite, {})
        if not table:
            lines += [f"## {suite}", "", "(no pairs: the characters are not there)", ""]
            continue
        ref = paper.get(suite) or (paper["ablation (MGN)"] if suite == "ablation" else {})
        lines += [f"## {suite}", "", "| method | PMD [95% interval] | ELS [95% interval] | pairs | characters | "
                  "ours - method, PMD [95%] | ours lower on | paper PMD | paper ELS |", "|---|---|---|---|---|---|---|---|---|"]
        for method, row in table.items():
            p = ref.get(method, {})
            d = metrics.get("comparisons", {}).get(suite, {}).get(method, {}).get("pmd")
            versus = ("", "") if d is None else (f"{d['mean']:+.2f} [{d['interval'][0]:+.2f}, {d['interval'][1]:+.2f}]",
                                                 f"{100 * d['lower_share']:.0f}%")
            lines.append(f"| {method} | {row['pmd']:.2f} [{row['pmd_interval'][0]:.2f}, {row['pmd_interval'][1]:.2f}] | "
                         f"{row['els']:.3f} [{row['els_interval'][0]:.3f}, {row['els_interval'][1]:.3f}] | {row['pairs']} | "
                         f"{row['characters']} | {versus[0]} | {versus[1]} | {p.get('pmd', '')} | {p.get('els', '')} |")
        fields = metrics.get("field_comparisons", {}).get(suite, {}).get("pmd")
        if fields:
            lines.append(f"\nThe fields alone, ours_no_ttt - paper_mlp_field, PMD: {fields['mean']:+.2f} "
                         f"[{fields['interval'][0]:+.2f}, {fields['interval'][1]:+.2f}], ours lower on "
                         f"{100 * fields['lower_share']:.0f}% of the characters.")
        code = metrics.get("pose_code_error_degrees", {}).get(suite)
        if code:
            lines.append(f"\nThe pose code's own error: its decoded bones {code['mean']:.1f} degrees "
                         f"[{code['interval'][0]:.1f}, {code['interval'][1]:.1f}] from the retargeted clip's it was fitted "
                         "to, on average over a character's bones and frames. "
                         + "; ".join(f"{m}: {what}" for m, what in REFERENCE_NOTES.items() if m in table)
                         + " (references, not methods: they read the GT rig).")
        if suite in ("stylized", "clothed", "hippo"):
            others = ", ".join(f"{k} {v['pmd']} / {v['els']}" for k, v in ref.items() if k != "ours")
            where = {"stylized": "Mixamo", "clothed": "MGN", "hippo": "SMAL hippo"}[suite]
            lines.append(f"\nPaper's baselines on its {where} set (PMD / ELS): {others}.")
        lines.append("")
    lines += ["## parts (part accuracy, %)", "", "| suite | ours [95% interval] | ours_no_inverse | ours_decoder |",
              "|---|---|---|---|"]
    for suite, row in suites.get("parts", {}).items():
        low, high = row.get("ours_interval", (float("nan"),) * 2)
        lines.append(f"| {suite} | {row.get('ours', float('nan')):.1f} [{low:.1f}, {high:.1f}] | "
                     f"{row.get('ours_no_inverse', float('nan')):.1f} | {row.get('ours_decoder', float('nan')):.1f} |")
    lines += ["\n`ours_decoder`: the shape decoder's parts alone, where ours may be read off the fitted skeleton "
              "(`prepare`'s parts \"bones\" or \"auto\"; nan where ours are the decoder's)."]
    lines += [f"\nPaper (Mixamo): ours {paper['parts']['ours']}%, SPT {paper['parts']['SPT']}%, "
              f"NBS {paper['parts']['NBS']}%.", "", "## goals", "",
              "A goal is met only when its whole 95% bootstrap interval (over characters) is on the right side of the "
              "target; a paired goal (\"ours better than X\") is the per-character difference.", "",
              "| goal | ours | 95% interval | met | short by |", "|---|---|---|---|---|"]
    for g in metrics["goals"]:
        short = "" if g["met"] else f"{g['short_by']:.3f}"
        lines.append(f"| {g['goal']} | {g['value']:.3f} | [{g['interval'][0]:.3f}, {g['interval'][1]:.3f}] | "
                     f"{'yes' if g['met'] else 'no'} | {short} |")
    lines += real_character_tables(metrics)
    lines += ["", "## per character", ""]
    for suite in ("stylized", "clothed", "game", "real", *QUADRUPED_SUITES):
        for r in metrics["per_character"].get(suite, []):
            cells = ", ".join(f"{m} {v['pmd']:.2f}/{v['els']:.3f}" for m, v in r.items() if isinstance(v, dict))
            lines.append(f"- {suite} {r['character']}{' ' + r['clip'] if 'clip' in r else ''} ({r['pairs']} pairs): {cells}")
    return "\n".join(lines) + "\n"


def real_character_tables(metrics: dict) -> list:
    """Markdown lines: per real character, each method's PMD / ELS over all its clips (the unit the
    intervals are drawn over), its clip count and its part accuracy (where its bone names give GT parts)."""
    from collections import Counter

    lines = []
    parts = {r["character"]: r["ours"] for r in metrics["per_character"].get("parts", []) if "ours" in r}
    for suite in ("real", "real-quadruped"):
        rows = metrics["per_character"].get(suite, [])
        methods = [m for m in SUITE_METHODS[suite] if any(m in r for r in rows)]
        if not rows or not methods:
            continue
        pmd_, els_ = ({m: per_character(rows, m, k) for m in methods} for k in ("pmd", "els"))
        clips = Counter(r["character"].split(" <- ")[0] for r in rows)  # rows are clips
        lines += ["", f"## {suite}, per character (PMD / ELS over all its clips)", "",
                  "| character | clips | " + " | ".join(methods) + " | parts % |", "|---|---|" + "---|" * (len(methods) + 1)]
        for name in pmd_[methods[0]]:
            cells = " | ".join(f"{pmd_[m][name]:.2f} / {els_[m][name]:.3f}" for m in methods)
            lines.append(f"| {name} | {clips[name]} | {cells} | "
                         + (f"{parts[name]:.1f}" if name in parts else "no GT parts") + " |")
    return lines


def plot(metrics: dict, path) -> Path:
    """PMD and ELS per method, one group of bars per suite."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from zpt_lib.io import atomic_path

    suites = [s for s in SUITE_METHODS if metrics["suites"].get(s)]
    methods = list(dict.fromkeys(m for s in suites for m in metrics["suites"][s]))
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.6))
    width = 0.8 / len(methods)
    colours = plt.get_cmap("tab20").colors  # one colour per method: tab10 repeats after ten
    for ax, key in zip(axes, ("pmd", "els")):
        for k, method in enumerate(methods):
            values = [metrics["suites"][s].get(method, {}).get(key, np.nan) for s in suites]
            ax.bar(np.arange(len(suites)) + k * width, values, width, label=method, color=colours[k % len(colours)])
        ax.set_xticks(np.arange(len(suites)) + 0.4 - width / 2, suites, rotation=20, ha="right")
        ax.set_ylabel({"pmd": "PMD x100 (lower is better)", "els": "ELS (higher is better)"}[key])
        if key == "els":
            ax.set_ylim(0.5, 1.0)
    # below the plots, so that no bar hides behind it
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=7, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def write_report(metrics: dict, folder, command: str | None = None) -> dict:
    """``eval.json`` (the record), ``eval.md`` and ``eval.png`` in ``folder``; returns the paths."""
    import json

    from zpt_lib.io import atomic_path
    from zpt_lib.records import write_record

    folder = Path(folder)
    json_path = write_record(folder / "eval.json", metrics, command)
    record = json.loads(json_path.read_text())
    md = folder / "eval.md"
    with atomic_path(md) as tmp:
        Path(tmp).write_text(markdown(metrics, record))
    return {"json": json_path, "markdown": md, "plot": plot(metrics, folder / "eval.png")}
