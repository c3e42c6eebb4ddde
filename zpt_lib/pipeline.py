"""Pose transfer end to end (design sections 3-4): ``prepare`` a character once, then ``transfer``
poses onto it, one at a time or a whole clip.

    from zpt_lib.io import load_character
    from zpt_lib.pipeline import prepare, transfer
    knight = prepare(load_character("knight.obj"))          # occupancy, shape code, parts (cached)
    posed = transfer(knight, pose_code)                      # (N, 3), the file's frame and vertex order

``prepare`` fits the shape code (decoder frozen) and predicts a part per vertex; the fit is cached
on disk by mesh and decoder hash (``.cache/shape_fits``), so a second ``prepare`` of the same mesh
takes a fraction of a second. ``transfer`` runs the pose field, with test-time training by
default, and maps the result back to the character's own frame and vertex order. The shipped
checkpoints are loaded by default (:func:`load_models`), so no training is needed.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from zpt_lib.config import REPO_ROOT

DEFAULT_CHECKPOINTS = REPO_ROOT / "checkpoints"


@dataclass
class Models:
    """The shipped (or given) modules: shape decoder with its training codes, prior, pose field,
    and the driving body for test-time training."""

    shape: object
    shape_codes: object
    prior: object
    field: object
    driving_body: object  # a zpt_lib.ttt.Subject with its rig
    folder: Path
    category: str = "human"
    #: the shape decoder's training characters (its checkpoint's names: dataset files, their copies,
    #: ``realdata/<file>`` for a real character it was trained on)
    shape_training: tuple = ()


_LOADED: dict = {}


def rested_models(models: Models) -> Models | None:
    """The models for characters of ``models``' category that rest other than in our T-pose
    (:data:`RESTED_FOLDER` beside them), or None where there are none (animals, another folder)."""
    folder = _rested_folder(models)
    return None if folder is None else load_models(folder, category=models.category)


def _rested_folder(models: Models) -> Path | None:
    """Where :func:`rested_models` loads from, or None where there are none (nothing is loaded)."""
    folder = Path(models.folder) / RESTED_FOLDER
    return folder if (folder / f"pose_{models.category}.pt").is_file() else None


def models_of(prepared: "Prepared", models: Models | None = None) -> Models:
    """The models a prepared character is posed with: those it was prepared with (its features are
    theirs), else ``models``, else the shipped ones."""
    return prepared.models or models or load_models()


def load_models(folder=DEFAULT_CHECKPOINTS, shape=None, category: str = "human") -> Models:
    """Load ``shape_<category>.pt`` (or the shape checkpoint ``shape``), ``pose_<category>.pt``
    (which holds the prior's decoder) and ``driving_body_<category>.npz`` from ``folder``, once
    per process. ``category``: "human" or "quadruped"."""
    folder = Path(folder)
    shape = Path(shape) if shape else folder / f"shape_{category}.pt"
    key = (folder, shape, category)
    if key not in _LOADED:
        from zpt_lib.pose import load_pose_field
        from zpt_lib.shape import load_shape
        from zpt_lib.ttt import load_driving_body

        shape_model, codes, info = load_shape(shape)
        field_, _ = load_pose_field(folder / f"pose_{category}.pt")
        body = load_driving_body(field_, folder / f"driving_body_{category}.npz")
        _LOADED[key] = Models(shape_model, codes, field_.prior, field_, body, folder, category,
                              tuple(info.get("data", {}).get("characters", ())))
    return _LOADED[key]


@dataclass
class Prepared:
    """A character ready for posing: its shape code, a part per vertex, M's view of it, and how it
    rests (a :class:`zpt_lib.rest.RestEstimate`; None: read as a T-pose)."""

    character: object
    code: np.ndarray
    parts: np.ndarray
    subject: object
    seconds: float
    meta: dict = field(default_factory=dict)
    rest: object = None
    #: the :class:`zpt_lib.joint_fit.JointFit` its joints came from (``joints="fit"``), or None
    joint_fit: object = None
    #: with ``rest="unpose"``: the rest estimate that was undone on the mesh (the subject is the mesh
    #: taken back to a T-pose, and poses are absolute), or None
    undone_rest: object = None
    #: the :class:`Models` it was prepared with and is posed with (:func:`models_of`) where they are
    #: not the ones given to :func:`prepare`: the rested ones, where its estimated rest chose them
    #: (``prepare(route=True)``); else None
    models: object = None

    def pose_codes(self, codes, prior) -> np.ndarray:
        """The pose codes (B, latent) the pose field is given for absolute poses ``codes``: taken
        relative to the character's rest when it was estimated (its limbs turned from where they
        rest, not from a T-pose), as they are otherwise."""
        return codes if self.rest is None else self.rest.relative_codes(prior, codes)

    def rest_in_words(self, prior) -> str:
        """How its rest was read, and what poses are taken from (:func:`zpt_lib.rest.describe_rest`)."""
        from zpt_lib.rest import describe_rest, no_human_in_words

        read = (describe_rest(self.rest, prior, told="rest_arms" in self.meta) if self.undone_rest is None
                else describe_rest(self.undone_rest, prior, undone=True))
        if self.meta.get("fits_a_human") is not False:
            return read
        if "rest_asked" in self.meta:  # the check read it as a T-pose
            return "rest: read as a T-pose: " + no_human_in_words(self.meta["human_fit"])
        return f"{read}; but {no_human_in_words(self.meta['human_fit'], read_anyway=True)}"

    def pose_rotations(self, rotations, prior) -> np.ndarray:
        """:meth:`pose_codes` for local rotations (T, J, 3, 3): what a rig bound at the rest plays."""
        return np.asarray(rotations) if self.rest is None else self.rest.relative_rotations(prior, rotations)


#: How a character's rest is read: "estimate" (:func:`zpt_lib.rest.estimate_rest`, humans; poses are
#: taken relative to it), "t-pose" (as the paper and the pose field's training bodies rest) or
#: "unpose" (humans, with fitted joints: the estimated rest undone on the mesh, which the shape decoder
#: and the field then read at a T-pose, :func:`zpt_lib.joint_fit.unposed`; poses stay absolute).
REST_CHOICES = ("estimate", "t-pose", "unpose")
#: What :func:`prepare` does with the rest of a mesh no human body fits (:func:`zpt_lib.rest.fits_a_human`:
#: the rest fit's distance beyond any human validation character's): "t-pose" (its rest read as our T-pose,
#: and ``parts="auto"`` the decoder's, since a human skeleton fitted to it says nothing either) or "estimate"
#: (read as any other's; ``zpt prepare`` says that no human body fits). "t-pose" since session 35: through the
#: test suites (``eval_compare_session35_no_human_*.json``) it flagged two real robots and no generated
#: character, the big Cyberpunk walker's PMD 43.4 -> 28.6 and the frog mech's 9.92 -> 9.82, the real suite's
#: paired -1.36 [-4.05, +0.00], no suite measurably worse.
NO_HUMAN_REST = "t-pose"
NO_HUMAN_CHOICES = ("t-pose", "estimate")
#: Where a character's joints come from: "fit" (humans: the field's joints fitted again on the
#: surface, :mod:`zpt_lib.joint_fit`) or "field" (as the pose field finds them, as the paper's M would).
JOINT_CHOICES = ("fit", "field")
#: Where a character's skin weights come from: "field" (the pose field's alone, as the paper's M; the
#: default) or "carried" (with fitted joints: the pose field's mixed with those carried over from the
#: body fitted to the surface, :data:`zpt_lib.joint_fit.CARRIED_WEIGHTS`). Not the default: both shares
#: chosen on the validation pools cost the real humanoids' surface on the test suites with TTT, with
#: no measurable PMD gain: a full share near the body (round 2) ELS 0.943 -> 0.794
#: (``eval_carried_weights.json``), a quarter share everywhere (round 3, chosen with TTT and an ELS
#: clause) 0.943 -> 0.899, -0.052 [-0.109, -0.015] (``eval_carried_quarter.json``,
#: ``eval_compare_session26.json``; ``benchmarks/skin_weights.py``). Or "heat" (with fitted joints: the
#: pose field's mixed with bone heat's on the character's own surface, :func:`zpt_lib.joint_fit.heat_weights`,
#: by :data:`zpt_lib.joint_fit.HEAT_WEIGHTS`; not the default either: on the test suites the real humanoids'
#: PMD no measurably different, -0.48 [-1.32, +0.37], their ELS 0.943 -> 0.934, -0.009 [-0.014, -0.003],
#: ``eval_compare_session29.json``; with the visibility test and the share tuned by TTT, session 30, their PMD
#: and ELS no measurably different but the exported rig's ELS lower, -0.008 [-0.015, -0.003],
#: ``eval_compare_session30_*.json``).
WEIGHT_CHOICES = ("field", "carried", "heat")
#: Where a character's parts come from (test-time training's volume term, the rig's rigid pieces, the
#: part accuracy reported): "decoder" (the shape decoder's, as the paper's) or "bones" (humans, with
#: fitted joints: the part most likely under both the decoder and bone heat on the fitted skeleton,
#: :func:`zpt_lib.parts.parts_with_bones`; the most often right on the validation pools,
#: ``benchmarks/carried_parts.py --sources --bones``, session 32; in test-time training it moves no pose
#: measurably, ``carried_parts_bones.json``; through the test suites as a default, session 33, the real
#: humanoids' parts +3.6 [+0.4, +7.5] points, but the clothed suite's -0.3 and the exported rig's game-like
#: PMD +0.09 [+0.02, +0.19], ``eval_compare_session33_parts_auto_*.json``: not the default) or "auto"
#: (humans with fitted joints on a rest read as it comes: the decoder's, unless the skeleton's parts
#: disagree with them on the arms, and then the skeleton's alone, as a decoder that misread an
#: A-posed character is sure of its wrong parts, :func:`zpt_lib.parts.parts_trusting_bones`, chosen on
#: A-posed validation copies, ``carried_parts_sources_arms.json``; "decoder" otherwise; its first form,
#: read on the whole mesh, through the test suites as a default, session 34, the real parts +6.8 [-3.3,
#: +21.0] points, not measurable, and the rig's real PMD +0.41 [+0.00, +1.13],
#: ``eval_compare_session34_trust_bones_*.json``: not the default).
PART_CHOICES = ("decoder", "bones", "auto")
DEFAULT_PARTS = "decoder"
#: How ``rest="unpose"`` takes a mesh back to a T-pose: ``rounds`` of reading its rest and undoing it,
#: then its ``joints`` fitted again on the un-posed mesh ("refit") or the last fit's carried back with
#: it ("carried"); the skin weights it un-poses by: the fitted body's "carried" by distance
#: (:func:`zpt_lib.joint_fit.carried_weights`) or "inpainted" where the surfaces do not face the same
#: way (:func:`zpt_lib.joint_fit.inpainted_weights`). Measured on the validation pools:
#: ``benchmarks/candidate_field.py``.
UNPOSE = {"rounds": 1, "joints": "refit", "weights": "carried"}
#: Where the models for characters that rest other than in our T-pose live, beside the shipped ones: a
#: shape decoder trained with a drawn-rest copy of every labelled body from the start and a pose field
#: trained on its T-posed bodies (``checkpoints/rested/``; ``benchmarks/rest_training.py``, session 38).
RESTED_FOLDER = "rested"
#: Whether :func:`prepare` lets the rest estimate choose the models by default: the rested ones
#: (:func:`rested_models`) where it turns a limb of a human that a human body fits, the given ones
#: otherwise.
ROUTE = False


def prepare(character, models: Models | None = None, progress: bool = False, rest: str = "estimate",
            on_stage=None, joints: str = "fit", weights: str = "field", unpose: dict | None = None,
            parts: str = DEFAULT_PARTS, no_human_rest: str | None = None, rest_arms: float | None = None,
            route: bool | None = None) -> Prepared:
    """Fit the character's shape code and parts (cached on disk by mesh hash), compute the pose
    field's features and joints for its vertices, and (humans) estimate how it rests: with
    ``rest="estimate"`` poses are then given relative to that rest, and with ``joints="fit"`` the
    field's joints are fitted again on the surface from it (:mod:`zpt_lib.joint_fit`), and with
    ``weights="carried"`` too the fitted body's skin weights are carried over and mixed with the
    field's (:func:`zpt_lib.ttt.with_carried`; no fitted joints, no carried weights), with
    ``weights="heat"`` bone heat's from the fitted joints (:func:`zpt_lib.joint_fit.heat_weights`). The rest
    estimate runs beside the shape fit, in a thread (the same results, about 1.5 s sooner on 2 cores:
    ``benchmarks/prepare_overlap.py``). ``progress``: a progress bar over the fit. ``on_stage``:
    called with the name of each stage as it ends (the command line times them; "read the rest" is
    then what is left of it after the fit). ``unpose``: with ``rest="unpose"``, settings other than
    :data:`UNPOSE`. ``parts``: :data:`PART_CHOICES`. Whether the fitted human body covers the mesh at all
    (:func:`zpt_lib.rest.fits_a_human`) goes into ``meta["fits_a_human"]`` (and its distance into
    ``meta["human_fit"]``); where it does not, ``no_human_rest`` (:data:`NO_HUMAN_CHOICES`; None:
    :data:`NO_HUMAN_REST`) says how the rest is read: "estimate" reads it all the same (a human in a
    bulky costume, ``zpt transfer --human``). ``meta["rest"]`` is the rest as it was read and, where
    the check changed it, ``meta["rest_asked"]`` the one asked for. ``rest_arms`` (humans, with
    ``rest="estimate"``): the upper arms' rest told in degrees below horizontal
    (:func:`zpt_lib.rest.told_rest`, ``meta["rest_arms"]``), not read; the estimate's fit still
    places the body for the joint fit, and a mesh no human body fits keeps the told rest. ``route``
    (None: :data:`ROUTE`; with ``rest="estimate"``): where the rest read turns a limb of a mesh a
    human body fits, the shape code and features are fitted again with :func:`rested_models` (when
    there are), which the character is then posed with (``meta["models"]``: "rested" or "given";
    ``meta["routable"]``: whether ``route=True`` does or would, asked for or not)."""
    from zpt_lib.rest import check_told_arms, estimate_rest, fits_a_human, told_rest
    from zpt_lib.shape import fit_character
    from zpt_lib.ttt import make_subject

    if rest not in REST_CHOICES:
        raise ValueError(f"rest must be one of {REST_CHOICES}, got {rest!r}")
    if joints not in JOINT_CHOICES:
        raise ValueError(f"joints must be one of {JOINT_CHOICES}, got {joints!r}")
    if weights not in WEIGHT_CHOICES:
        raise ValueError(f"weights must be one of {WEIGHT_CHOICES}, got {weights!r}")
    if rest == "unpose" and joints != "fit":
        raise ValueError("rest='unpose' needs joints='fit': the mesh is un-posed by the body fitted to it")
    if parts not in PART_CHOICES:
        raise ValueError(f"parts must be one of {PART_CHOICES}, got {parts!r}")
    if parts == "bones" and (joints != "fit" or rest == "unpose"):
        raise ValueError("parts='bones' reads the parts off the fitted joints: it needs joints='fit' and "
                         f"a rest of 'estimate' or 't-pose', got joints={joints!r}, rest={rest!r}")
    no_human_rest = NO_HUMAN_REST if no_human_rest is None else no_human_rest
    if no_human_rest not in NO_HUMAN_CHOICES:
        raise ValueError(f"no_human_rest must be one of {NO_HUMAN_CHOICES}, got {no_human_rest!r}")
    if rest_arms is not None and rest != "estimate":
        raise ValueError(f"rest_arms tells the rest instead of estimating it: it needs rest='estimate', got {rest!r}")
    if rest_arms is not None:
        check_told_arms(rest_arms)  # before any fit
    if unpose is not None and rest != "unpose":
        raise ValueError(f"unpose settings {unpose!r} are for rest='unpose', not rest={rest!r}")
    settings = {**UNPOSE, **(unpose or {})}
    if (set(settings) != set(UNPOSE) or settings["joints"] not in ("refit", "carried") or settings["rounds"] < 1
            or settings["weights"] not in ("carried", "inpainted")):
        raise ValueError("unpose settings are rounds (>= 1), joints ('refit' or 'carried') and weights "
                         f"('carried' or 'inpainted'), got {unpose!r}")
    models = models or load_models()
    on_stage = on_stage or (lambda stage: None)
    human = models.category == "human"
    if rest_arms is not None and not human:
        raise ValueError(f"rest_arms tells a human's arms; these models are for {models.category}s")
    if parts == "auto" and not (human and joints == "fit" and rest != "unpose"):
        parts = "decoder"
    if parts == "bones" and not human:
        raise ValueError(f"parts='bones' reads the parts off a human's fitted joints; these models are for "
                         f"{models.category}s, whose joints are not fitted: use parts='decoder'")
    # The rest estimate needs nothing from the shape fit, and both are loops of small tensor steps
    # that leave a core partly idle, so it runs in a thread beside the fit (benchmarks/prepare_overlap.py).
    with ThreadPoolExecutor(max_workers=1) as beside:
        estimate = None
        if human and (rest != "t-pose" or joints == "fit"):
            estimate = beside.submit(estimate_rest, character.vertices, character.faces, models.driving_body,
                                     models.prior)
        fit = fit_character(models.shape, character, init=models.shape_codes, progress=progress)
        subject = make_subject(models.field, character.vertices, character.faces, fit.code, parts=fit.parts)
        on_stage("fit the shape code and parts" + (" (cached)" if fit.meta.get("cached") else ""))
        if estimate is not None:
            estimate = estimate.result()
            on_stage("read the rest")
    meta = {"cached": fit.meta.get("cached", False), "joints": "field", "weights": "field", "rest": rest,
            "parts": "decoder"}
    if estimate is not None:  # no human body covers the mesh: its rest cannot be read off one
        meta["human_fit"], meta["fits_a_human"] = estimate.chamfer, fits_a_human(estimate)
        if not meta["fits_a_human"] and no_human_rest == "t-pose":
            parts = "decoder" if parts == "auto" else parts
            if rest != "t-pose" and rest_arms is None:
                meta["rest_asked"], meta["rest"] = rest, "t-pose"
                rest = "t-pose"
    if rest_arms is not None:  # the user's word on how the arms rest, flagged mesh or not
        estimate, meta["rest_arms"] = told_rest(estimate, models.prior, rest_arms), float(rest_arms)
    meta["models"] = "given"
    # whether route=True reads it with the rested models (said even where it is not asked for)
    meta["routable"] = bool(human and rest == "estimate" and estimate.turned(models.prior)
                            and _rested_folder(models) is not None)
    if meta["routable"] and (ROUTE if route is None else route):
        # read at its own rest, by the decoder and field that know other rests than ours
        models, meta["models"] = rested_models(models), "rested"
        fit = fit_character(models.shape, character, init=models.shape_codes, progress=progress)
        subject = make_subject(models.field, character.vertices, character.faces, fit.code, parts=fit.parts)
        meta["cached"] = fit.meta.get("cached", False)
        on_stage("fit the shape code and parts of a character at its own rest" + (" (cached)" if meta["cached"] else ""))
    fitted = None
    if estimate is not None and joints == "fit":
        fitted = fit_joints_of(subject, character, models, estimate)
        # un-posed, the weights are carried onto the un-posed mesh instead (_prepared_unposed)
        subject = _with_joints(subject, fitted.joints, character, models, fitted,
                               weights="field" if rest == "unpose" else weights)
        meta["joints"], meta["weights"] = "fit", weights
        on_stage("fit the joints")
    if rest == "unpose" and human:
        return _prepared_unposed(character, models, estimate, fitted, meta, progress, mixed=weights,
                                 on_stage=on_stage, seconds=fit.seconds, **settings)
    found = fit.parts
    if parts in ("bones", "auto") and fitted is not None:
        subject, meta["parts"] = _with_bone_parts(subject, character, models, fitted.joints, weights, parts)
        found = subject.parts
        on_stage("read the parts off the joints")
    return Prepared(character, fit.code, found, subject, fit.seconds, meta,
                    estimate if rest == "estimate" else None, fitted,
                    models=models if meta["models"] == "rested" else None)


def decoder_part_probabilities(subject, models: Models) -> np.ndarray:
    """(N, K) the shape decoder's part probabilities at a subject's vertices: the last K columns of
    M's features (:meth:`zpt_lib.nets.PoseField.features`), whatever parts the subject carries."""
    return subject.features[:, -models.shape.config.n_parts:].numpy()


def _with_bone_parts(subject, character, models: Models, joints, weights: str, parts: str = "bones"):
    """``(subject, source)``: ``subject`` with its parts read off the fitted ``joints`` (J, 3) by bone heat
    and the decoder's part probabilities in its features: ``parts="bones"``, their product
    (:func:`zpt_lib.parts.parts_with_bones`, source "bones"); ``"auto"``, the decoder's unless the
    bones disagree with them on the arms (:func:`zpt_lib.parts.parts_trusting_bones`, source
    "decoder" or "bones alone"). With ``weights="heat"`` the subject already carries that bone heat,
    which is reused."""
    from dataclasses import replace

    from zpt_lib.joint_fit import HEAT_WEIGHTS, heat_weights
    from zpt_lib.parts import parts_trusting_bones, parts_with_bones

    if weights == "heat" and HEAT_WEIGHTS["visible"]:
        heat = subject.carried_weights
    else:
        heat = heat_weights(character.vertices, character.faces, joints, models.prior.config.parents, visible=True)
    names, decoder = models.prior.config.joint_names, decoder_part_probabilities(subject, models)
    if parts == "bones":
        return replace(subject, parts=parts_with_bones(decoder, heat, names)), "bones"
    found, trusted = parts_trusting_bones(decoder, heat, names)
    return (replace(subject, parts=found), "bones alone") if trusted else (subject, "decoder")


def fit_joints_of(subject, character, models: Models, estimate):
    """The :class:`zpt_lib.joint_fit.JointFit` of a character from its rest estimate, held near the
    joints the field found on it (``subject``)."""
    from zpt_lib.joint_fit import fit_joints

    return fit_joints(character.vertices, character.faces, models.driving_body, models.prior, estimate,
                      subject.joints[0].numpy())


def _with_joints(subject, joints, character, models: Models, fitted, weights: str):
    """``subject`` with ``joints`` (J, 3) put in and, as ``weights`` says (:data:`WEIGHT_CHOICES`), skin
    weights to mix with the field's: the fitted body's carried over to it ("carried") or bone heat's
    from those joints ("heat"), on ``character``'s vertices, in the subject's order."""
    from dataclasses import replace

    import torch

    from zpt_lib.joint_fit import CARRIED_WEIGHTS, HEAT_WEIGHTS, carried_share, carried_weights, heat_weights

    subject = replace(subject, joints=torch.as_tensor(np.asarray(joints, np.float32))[None])
    if weights == "field":
        return subject
    if weights == "heat":
        mixed = heat_weights(character.vertices, character.faces, joints, models.prior.config.parents,
                             visible=HEAT_WEIGHTS["visible"])
        return replace(subject, carried_weights=mixed, carried_share=np.full(len(mixed), HEAT_WEIGHTS["share"], np.float32))
    carried, distance = carried_weights(character.vertices, fitted.body_vertices, models.driving_body.skin_weights)
    return replace(subject, carried_weights=carried, carried_share=carried_share(distance, **CARRIED_WEIGHTS))


def _prepared_unposed(character, models: Models, estimate, fitted, meta: dict, progress: bool, mixed: str,
                      on_stage, seconds: float, rounds: int, joints: str, weights: str) -> Prepared:
    """``rest="unpose"``: the character taken back to a T-pose by the body fitted to it
    (:func:`zpt_lib.joint_fit.unposed`, by its skin weights carried or inpainted), ``rounds`` times (each round reads the
    rest of the mesh the last one left), its shape code and parts fitted and M's features computed on
    that mesh; its joints fitted again there (``joints="refit"``) or the last fit's carried back
    (``"carried"``). The file's vertex order and frame are kept, so posed results map back to the file
    as they do otherwise."""
    from zpt_lib.character import Character
    from zpt_lib.joint_fit import carried_weights, inpainted_weights, read_rest_rotations, unposed
    from zpt_lib.rest import estimate_rest
    from zpt_lib.shape import fit_character
    from zpt_lib.ttt import make_subject

    first, mesh, subject = estimate, character, None
    for k in range(rounds):
        if k:  # the rest the last round left, read again
            estimate = estimate_rest(mesh.vertices, mesh.faces, models.driving_body, models.prior)
            if not estimate.turned(models.prior):
                break
            fitted = fit_joints_of(subject, mesh, models, estimate)
        body = fitted.body_vertices, models.driving_body.skin_weights
        by = (inpainted_weights(mesh.vertices, mesh.faces, body[0], models.driving_body.faces, body[1])[0]
              if weights == "inpainted" else carried_weights(mesh.vertices, *body)[0])
        back, t_joints = unposed(mesh.vertices, fitted.joints, read_rest_rotations(models.prior, estimate),
                                 list(models.prior.config.parents), by)
        before, mesh = mesh, Character(back, character.faces, name=f"{character.name} (un-posed)",
                                       transform=character.transform)
        fit = fit_character(models.shape, mesh, init=models.shape_codes, progress=progress)
        seconds += fit.seconds
        subject = make_subject(models.field, back, character.faces, fit.code, parts=fit.parts)
    if joints == "refit":
        before = mesh
        fitted = fit_joints_of(subject, mesh, models, estimate_rest(mesh.vertices, mesh.faces, models.driving_body,
                                                                    models.prior))
        t_joints = fitted.joints
    subject = _with_joints(subject, t_joints, before, models, fitted, mixed)
    on_stage("un-pose the mesh")
    meta = {**meta, "unpose": {"rounds": rounds, "joints": joints, "weights": weights}}
    return Prepared(character, fit.code, fit.parts, subject, seconds, meta, None, fitted, first)


def as_pose_codes(pose, prior) -> np.ndarray:
    """Pose codes (B, latent) from a code (latent,), codes (B, latent), or our skeleton's local
    rotations (J, 3, 3) / (B, J, 3, 3). Anything else is an error that says what was expected."""
    from zpt_lib.retarget import code_from_rotations

    pose = np.asarray(pose, np.float32)
    latent, joints = prior.config.latent_dim, prior.n_joints
    if pose.shape[-1:] == (latent,) and pose.ndim in (1, 2):
        return pose.reshape(-1, latent)
    if pose.shape[-3:] == (joints, 3, 3) and pose.ndim in (3, 4):
        return code_from_rotations(prior, pose.reshape(-1, joints, 3, 3))
    raise ValueError(f"a pose must be a {latent}-D code, (B, {latent}) codes, or ({joints}, 3, 3) joint rotations "
                     f"(optionally batched); got an array of shape {pose.shape}")


def transfer(prepared: Prepared, pose, ttt: bool = True, models: Models | None = None, ttt_config=None,
             frame: str = "file") -> np.ndarray:
    """Pose the character: (N, 3) for one pose, (B, N, 3) for a batch, in the file's frame and
    vertex order (``frame="normalised"`` for the normalised frame). ``ttt``: test-time training.
    The pose is absolute (from a T-pose, as clips give it); it is taken relative to the
    character's estimated rest (:meth:`Prepared.pose_codes`)."""
    models = models_of(prepared, models)
    codes = prepared.pose_codes(as_pose_codes(pose, models.prior), models.prior)
    posed = _posed(prepared, codes, ttt, models, ttt_config, frame)
    return posed[0] if np.asarray(pose).ndim in (1, 3) else posed


def _posed(prepared: Prepared, codes, ttt: bool, models: Models, ttt_config, frame: str) -> np.ndarray:
    """(B, N, 3): the field's codes (already relative to the rest) posed, tuned per pose when ``ttt``."""
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    params = None
    if ttt:
        params, _ = fine_tune(models.field, prepared.subject, models.driving_body, codes,
                              ttt_config or TTTConfig.for_category(models.category))
    return _in_frame(prepared, deform_with(models.field, prepared.subject, codes, params), frame)


def _in_frame(prepared: Prepared, posed, frame: str) -> np.ndarray:
    """Posed vertices (B, N, 3) in the file's frame (``frame="file"``) or as they are (normalised)."""
    return np.stack([prepared.character.vertices_in_file_frame(v) for v in posed]) if frame == "file" else posed


def transfer_clip(prepared: Prepared, codes, ttt: bool = True, batch: int = 8, models: Models | None = None,
                  ttt_config=None, progress: bool = True, frame: str = "file", ttt_once: bool = False,
                  ttt_keys: int | None = None, ttt_softness: float | None = None) -> np.ndarray:
    """A whole clip (T, latent) onto one prepared character, ``batch`` frames per pass, with a
    progress bar. Returns (T, N, 3). ``ttt_once``: test-time training runs once for the clip
    instead of once per frame: ``ttt_keys`` key frames spread over the clip's poses (default
    :data:`zpt_lib.ttt.CLIP_KEYS`; :func:`zpt_lib.ttt.key_poses`) are tuned as the per-frame path
    tunes a frame, and every frame is posed with a blend of the keys' tuned heads weighted by how
    near its pose is to theirs (``ttt_softness``, default :data:`zpt_lib.ttt.CLIP_SOFTNESS`;
    :func:`zpt_lib.ttt.key_pose_weights`): several times faster on a long clip."""
    from tqdm.auto import tqdm

    from zpt_lib.ttt import CLIP_KEYS, CLIP_SOFTNESS, blend_heads, deform_with, key_pose_weights, key_poses

    models = models_of(prepared, models)
    codes = prepared.pose_codes(np.asarray(codes, np.float32), models.prior)
    out = []
    with tqdm(total=len(codes), desc=f"posing {prepared.character.name}", unit="frame", disable=not progress) as bar:
        tuned = weights = None
        if ttt and ttt_once:
            bar.set_postfix_str("tuning the key frames")
            keys = key_poses(codes, CLIP_KEYS if ttt_keys is None else ttt_keys)
            tuned = tune_in_batches(models, prepared, codes[keys], ttt_config, batch)
            weights = key_pose_weights(codes, codes[keys], CLIP_SOFTNESS if ttt_softness is None else ttt_softness)
            bar.set_postfix_str("")
        for a in range(0, len(codes), batch):
            chunk = codes[a:a + batch]
            if ttt_once or not ttt:
                params = None if tuned is None else blend_heads(tuned, weights[a:a + batch])
                out.append(_in_frame(prepared, deform_with(models.field, prepared.subject, chunk, params), frame))
            else:
                out.append(_posed(prepared, chunk, ttt, models, ttt_config, frame))
            bar.update(len(chunk))
    return np.concatenate(out)


def tune_in_batches(models: Models, prepared: Prepared, codes, ttt_config=None, batch: int = 8) -> dict:
    """One copy of M's tuned heads per pose code (B, latent), tuned ``batch`` poses at a time as
    :func:`transfer` tunes them (so memory stays that of one batch)."""
    import torch

    from zpt_lib.ttt import TTTConfig, fine_tune

    copies = [fine_tune(models.field, prepared.subject, models.driving_body, codes[a:a + batch],
                        ttt_config or TTTConfig.for_category(models.category))[0] for a in range(0, len(codes), batch)]
    return {k: torch.cat([c[k] for c in copies]) for k in copies[0]}


def rig(prepared: Prepared, clips: dict | None = None, models: Models | None = None, names: str = "cmu",
        ttt: bool = True, ttt_config=None, progress: bool = True, joints_per_vertex: int = 4):
    """The character as a skinned rig (:class:`zpt_lib.rig_export.Rig`, in file units, y up): the
    joints M finds on it, its skinning weights tuned by test-time training over the clips' frames
    (up to :data:`zpt_lib.ttt.TUNING_POSES`, spread over them) or, with no clips, over a few
    poses that move every joint; ``joints_per_vertex`` 4 (glTF's one set, every engine) or 8 (a
    second set, for engines that read it); separate pieces the parts put in one part
    bound rigidly. ``clips`` ({name: pose codes (T, latent)}) become skeletal animation; ``names``:
    "cmu" or "mixamo" bone names. Write it with :func:`zpt_lib.rig_export.save_rigged_glb`."""
    import torch
    from tqdm.auto import tqdm

    from zpt_lib import rig_export as X
    from zpt_lib.ttt import tuning_poses

    models = models_of(prepared, models)
    character, prior = prepared.character, models.prior
    clips = {name: np.asarray(codes, np.float32).reshape(-1, prior.config.latent_dim) for name, codes in (clips or {}).items()}
    # the rig is bound at the character's rest: tuned, and its clips played, relative to it
    relative = {name: prepared.pose_codes(codes, prior) for name, codes in clips.items()}
    with tqdm(total=2, desc=f"rigging {character.name}", unit="step", disable=not progress) as bar:
        tuning = None
        if ttt:
            tuning = tuning_poses(np.concatenate(list(relative.values())) if clips else
                                  prepared.pose_codes(X.exercise_poses(prior, models.category), prior))
        result = X.character_rig(models, prepared.subject, prepared.parts, tuning, ttt_config, names,
                                 joints_per_vertex=joints_per_vertex)
        bar.update()
        with torch.no_grad():
            result.clips = {name: prepared.pose_rotations(prior.decode(torch.as_tensor(codes)).numpy(), prior)
                            .astype(np.float32) for name, codes in clips.items()}
        bar.update()
    return X.in_export_frame(result, character)
