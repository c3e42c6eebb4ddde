"""A character's rest pose, estimated from its bare mesh, and poses taken relative to it.

The pose field was trained on bodies that rest in a T-pose: it moves a rest mesh as if its arms
were straight out and its legs straight down. Real characters often rest in an A-pose (arms 30-60
degrees below horizontal) or with a stance. Given an absolute pose (the arms hanging at 80
degrees), the field would then add the pose to the A-pose and overshoot.

So before the field runs (beyond the paper, which assumes a T-pose):

1. :func:`estimate_rest` poses the driving body (the rigged training body that test-time training
   already ships with) by a pose code, stretched per axis and shifted, until its surface covers the
   character's (a symmetric chamfer distance): the code's limbs say how the character's limbs rest.
2. :func:`relative_to_rest` turns each pose into the pose relative to that rest: every limb whose
   rest is a pose (T or A arms, a stance; :func:`zpt_lib.retarget.rest_is_a_pose`) is turned from
   where the character's limb rests, not from our T-pose, to where the pose puts it.

The same undoing, given a rig's *known* rest, is the ``ours_rest_known`` reference of the real suite
(:mod:`zpt_lib.evaluate`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

#: Limbs whose estimated rest is within this many degrees of our T-pose are read as resting in it
#: (the estimate's own noise on T-posed characters is of this order). Chosen on the validation
#: pool: ``benchmarks/rest_estimate.py``.
T_POSE_DEGREES = 15.0
#: Above this final distance of the rest fit (:attr:`RestEstimate.chamfer`) no human body covers the
#: mesh, and a rest read off the fitted body's arms means nothing: :func:`zpt_lib.pipeline.prepare` then
#: reads the rest as our T-pose (:func:`fits_a_human`). 1.2 x the largest distance on any human
#: validation character (0.0785, an A-posed game-like one); every non-human validation character (the
#: animals' validation pools handed to the human models, from 0.147 up) is above it
#: (``benchmarks/human_fit.py``, ``human_fit.json``, session 35).
HUMAN_FIT_CHAMFER = 0.0942


@dataclass(frozen=True)
class RestEstimate:
    """How a character rests, as our skeleton's limb bones."""

    code: np.ndarray  # (latent,) the pose code that best covers the mesh with the driving body
    bones: list  # (joint, end) pairs: the limb bones
    directions: np.ndarray  # (bones, 3) their rest directions on the character, our frame (x left, y up, z forward)
    chamfer: float  # the fit's final symmetric chamfer distance (normalised units: the body is 1 tall)
    t_pose_degrees: float = T_POSE_DEGREES  # limbs within this of our T-pose are read as resting in it
    #: every start's final fit, where the joint fit goes on from (:mod:`zpt_lib.joint_fit`): the
    #: "codes" (S, latent), "log_scales" (S, 3) and "shifts" (S, 3) of the body, and its "chamfers" (S,)
    starts: dict | None = None

    def turned(self, prior) -> list:
        """The limbs (joint names) that poses are turned from (:func:`turned_limbs`)."""
        names = prior.config.joint_names
        return [names[j] for j in turned_limbs(prior, self.bones, self.directions, self.t_pose_degrees)]

    def relative_codes(self, prior, codes) -> np.ndarray:
        """Pose codes (T, latent) relative to this rest (:func:`codes_relative_to_rest`)."""
        return codes_relative_to_rest(prior, codes, self.bones, self.directions, self.t_pose_degrees)

    def relative_rotations(self, prior, rotations):
        """Local rotations (T, J, 3, 3) relative to this rest (:func:`relative_to_rest`)."""
        import torch

        rotations = torch.as_tensor(np.asarray(rotations, np.float64))
        return relative_to_rest(rotations, prior, self.bones, self.directions, self.t_pose_degrees).numpy()

    def upper_arm_degrees(self) -> dict:
        """{side: the upper arm's angle below horizontal} (0: a T-pose, about 45: an A-pose)."""
        from zpt_lib.retarget import below_horizontal_degrees

        return {side: below_horizontal_degrees(0.0, self.directions[k])
                for side in ("Left", "Right") for k, (b, _) in enumerate(self.bones) if b == f"{side}Arm"}


def _degrees_forward(direction) -> float:
    """How far a unit bone direction points forward (+z) of the body's side plane, in degrees."""
    return float(np.degrees(np.arcsin(np.clip(direction[2], -1.0, 1.0))))


def fits_a_human(estimate: RestEstimate) -> bool:
    """Whether the human body fitted by the rest estimate covers the mesh (:data:`HUMAN_FIT_CHAMFER`)."""
    return estimate.chamfer <= HUMAN_FIT_CHAMFER


def no_human_in_words(chamfer: float, read_anyway: bool = False) -> str:
    """What :meth:`zpt_lib.pipeline.Prepared.rest_in_words` says of a mesh no human body fits
    (``chamfer``: the rest fit's distance; ``read_anyway``: its rest was read all the same, so the
    option that does so is not offered)."""
    anyway = "" if read_anyway else "a human in a bulky costume: --human reads its rest all the same; "
    return (f"no human body fits this mesh (the fitted body's distance {chamfer:.3f}, above {HUMAN_FIT_CHAMFER:g}): "
            f"a human pose may come out wrong on it ({anyway}a four-legged character: --category quadruped)")


def describe_rest(estimate: RestEstimate | None, prior, undone: bool = False, told: bool = False) -> str:
    """How a character's rest was read, in words: what poses are taken relative to (``undone``: the
    rest was undone on the mesh instead, ``--rest unpose``; ``told``: its arms were told,
    :func:`told_rest`)."""
    if estimate is None:
        return "rest: read as a T-pose (not estimated: --rest t-pose, or a four-legged character)"
    arms, turned = estimate.upper_arm_degrees(), estimate.turned(prior)
    what = (f"{len(turned)} limbs turned: {', '.join(turned)}" if turned else "none turned")
    then = (f"undone on the mesh, poses absolute ({what})" if undone else
            f"poses are taken relative to it ({what})" if turned else "read as a T-pose")
    return (f"rest: {'told' if told else 'estimated'}, upper arms {round(arms['Left']):d} / {round(arms['Right']):d} "
            "degrees below horizontal (left / right); " + then)


def t_pose_directions(prior, bones) -> np.ndarray:
    """Unit directions (bones, 3) of ``bones`` in our T-pose (no rotation), float64."""
    import torch

    from zpt_lib.retarget import bone_directions

    return bone_directions(prior, torch.eye(3).expand(1, prior.n_joints, 3, 3), bones)[0].double().numpy()


def limb_bones(prior) -> list:
    """(joint, end) of every limb of the prior's skeleton whose rest is a pose convention."""
    from zpt_lib.retarget import skeleton_for

    skeleton = skeleton_for(prior.config.joint_names)
    return [(j, skeleton.primary_child[j]) for j in prior.config.joint_names if j in skeleton.limb_joints]


def symmetric_chamfer(points, target, target_tree=None):
    """Mean distance from each of ``points`` (n, 3; a torch tensor with gradients) to its nearest
    ``target`` point (m, 3) plus the same from each target point to its nearest of ``points``. The
    nearest points are found by k-d trees, without gradients, and the distances of those pairs
    then taken with them: the value and gradient of the chamfer distance, without an n x m matrix.
    ``target_tree``: a :class:`scipy.spatial.cKDTree` of ``target``, when a loop already built it."""
    import torch
    from scipy.spatial import cKDTree

    fixed = points.detach().numpy()
    to_target = (target_tree or cKDTree(target.numpy())).query(fixed)[1]
    to_points = cKDTree(fixed).query(target.numpy())[1]
    return ((points - target[torch.as_tensor(to_target)]).norm(dim=1).mean()
            + (target - points[torch.as_tensor(to_points)]).norm(dim=1).mean())


def _axis_rotation(axis: str, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def rest_rotations(names, arms: float = 0.0, elbows: float = 0.0, thighs: float = 0.0, knees: float = 0.0,
                   sweep: float = 0.0):
    """Our skeleton's local rotations (J, 3, 3) of a rest, in degrees: upper arms ``arms`` below
    horizontal, elbows bent forward, thighs out to the side, knees bent back (0: our T-pose; our
    frame is x left, y up, z forward, the left arm along +x); ``sweep`` then turns each lowered upper
    arm about the vertical axis, forward (> 0) or back (< 0) of the body's side plane."""
    local = np.tile(np.eye(3), (len(names), 1, 1))
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        local[names.index(f"{side}Arm")] = _axis_rotation("z", -sign * arms)
        if sweep:
            local[names.index(f"{side}Arm")] = _axis_rotation("y", -sign * sweep) @ local[names.index(f"{side}Arm")]
        local[names.index(f"{side}ForeArm")] = _axis_rotation("y", -sign * elbows)
        local[names.index(f"{side}UpLeg")] = _axis_rotation("z", sign * thighs)
        local[names.index(f"{side}Leg")] = _axis_rotation("x", knees)
    return local


#: Where the fit starts: upper arms this many degrees below horizontal, the rest straight. One start
#: is not enough: from arms down, the fit stays there on a T-posed character whose arms run out
#: to the sides (the hanging arms cover its torso and cape well enough); from a T-pose, likewise.
START_ARMS = (0.0, 40.0, 80.0)


#: Which limbs the estimate reads: "arms" (the upper arms; elbows, hips and knees read as straight),
#: "arms_side" (only how far the upper arms hang below horizontal: their forward or backward sweep
#: dropped, the arm kept in the body's side plane) or "all". Chosen on the validation pool: the arms
#: alone did as well as every limb on A-posed characters and cost nothing on T-posed ones, where
#: reading every limb cost PMD (``benchmarks/results/rest_estimate.json``: a few degrees of estimated
#: elbow or knee bend that was not there); dropping the sweep then turned 1 of 40 T-posed copies
#: instead of 2 (wings had pulled a T-posed character's arms 18 degrees back) and read the A-posed
#: arms 0.12 degrees [+0.05, +0.22] worse, within the round's margin of 1 degree
#: (``rest_estimate_sweep.json``, ``benchmarks/rest_estimate_speed.py --round sweep --characters 40``).
REST_LIMBS = "arms_side"
LIMB_CHOICES = ("arms", "arms_side", "all")
#: Which start's fit the estimate reads: "closest" (the lowest chamfer distance) or "plausible" (the
#: closest whose reading of the limbs it keeps :func:`plausible` leaves as it is; the closest when
#: none is: :func:`closest_plausible`). Measured on the validation pool: ``benchmarks/rest_arm_sweep.py``.
START_CHOICE = "closest"
START_CHOICES = ("closest", "plausible")
#: what an estimate keeps of each start's final fit (:attr:`RestEstimate.starts`)
START_FIT_KEYS = ("codes", "log_scales", "shifts", "chamfers")


#: Adam steps of the rest fit. Chosen on the validation pool (``benchmarks/rest_estimate_speed.py``):
#: 100 read the arms as well as 200 did (better on one A-posed character, which the longer fit
#: read as a T-pose), in half the time; fewer samples cost accuracy.
REST_STEPS = 100

#: After this many steps only the closest start goes on (None: all of them, to the end). The starts
#: are independent (Adam's steps are per element), so the one kept ends where it would have (up to
#: float rounding) when it is the one that would have ended closest. On the validation pool
#: (``benchmarks/rest_estimate_speed.py --round race``) 10 steps passed the rule (1.6 s a fit
#: instead of 2.2 s on an AMD EPYC, the arms read as well, no T-posed copy turned). It stays off:
#: that pool's rests have the arms 0-60 degrees down, the real characters' go to 80, and there the
#: start closest after 10 steps is often not the one closest at the end (a check of the readings,
#: ``benchmarks/rest_readings_real.py``: the astronauts' arms moved 11-15 degrees, the armless bee
#: mech was read with arms). Turning it on needs a validation pool that spans such rests.
REST_RACE = None

#: Not here, measured and dropped: a chamfer that leaves the mesh's samples farthest from the body
#: out of the fit, meant for capes (``rest_estimate_trim.json``, run at commit 5090e17): leaving out
#: 10-30% turned 3-5 of 40 T-posed validation copies instead of 2, a T-posed character's own arms
#: then being among the samples left out. And a T-pose test (``rest_estimate_t_test.json``, run at
#: commit 52f074d): when the arms are read turned, refit with the upper arms held at our T-pose and
#: read a T-pose if that fit ends within a margin of the estimate's distance; no margin up to 10%
#: changed any of the 80 readings (the caped T-posed copy's held fit is more than 10% farther).


def estimate_rest(vertices, faces, driving_body, prior, steps: int = REST_STEPS, points: int = 2000,
                  lr: float = 0.03, w_code: float = 1e-4, seed: int = 0, starts=START_ARMS, cache: bool = True,
                  limbs: str = REST_LIMBS, race: int | None = REST_RACE, limits: dict | None = None,
                  start_choice: str = START_CHOICE) -> RestEstimate:
    """Fit the driving body (a :class:`zpt_lib.ttt.Subject` with its rig) to the mesh (normalised
    frame): a pose code, a scale per axis and a shift, ``steps`` Adam steps on the symmetric chamfer
    distance between ``points`` surface samples of each, from each of ``starts`` (upper-arm angles;
    the codes held near their start by ``w_code``), all at once (after ``race`` steps, only the one
    closest so far goes on: :data:`REST_RACE`); the closest fit is kept (``start_choice="plausible"``:
    the closest plausible one, :func:`closest_plausible`), and any
    limb outside what a rest can be (:func:`plausible`; ``limits`` over :data:`PLAUSIBLE`) is put back to our rest; ``limbs="arms"``
    keeps only the upper arms (:func:`arms_only`), ``"arms_side"`` only how far they hang down. Deterministic for a given ``seed``; cached on
    disk by mesh, body and settings (``.cache/rest_estimates``), since it runs once per character
    (about 5 s on 2 cores)."""
    import hashlib

    from zpt_lib.config import cache_dir
    from zpt_lib.shape import mesh_hash, model_hash

    if limbs not in LIMB_CHOICES:
        raise ValueError(f"limbs must be one of {LIMB_CHOICES}, got {limbs!r}")
    if start_choice not in START_CHOICES:
        raise ValueError(f"start_choice must be one of {START_CHOICES}, got {start_choice!r}")
    settings = repr((steps, points, lr, w_code, seed, tuple(starts), race, mesh_hash(driving_body.vertices, driving_body.faces),
                     model_hash(prior), "starts kept"))
    key = f"{mesh_hash(vertices, faces)}-{hashlib.sha1(settings.encode()).hexdigest()[:16]}"
    path = cache_dir("rest_estimates") / f"{key}.npz"
    if cache and path.is_file():
        with np.load(path) as z:
            fitted = RestEstimate(z["code"], limb_bones(prior), z["directions"], float(z["chamfer"]),
                                  starts={k: z[k] for k in START_FIT_KEYS})
    else:
        fitted = _fit_rest(vertices, faces, driving_body, prior, steps, points, lr, w_code, seed, starts, race)
        if cache:
            from zpt_lib.io import atomic_path

            with atomic_path(path) as tmp:
                with open(tmp, "wb") as fh:
                    np.savez(fh, code=fitted.code, directions=fitted.directions, chamfer=fitted.chamfer, **fitted.starts)
    if start_choice == "plausible":
        fitted = closest_plausible(prior, fitted, limits, limbs)
    directions = plausible(prior, fitted.bones, fitted.directions, limits)
    if limbs != "all":
        directions = arms_only(prior, fitted.bones, directions, sweep=limbs == "arms")
    return replace(fitted, directions=directions)


#: What a resting limb can be (degrees): upper arms from this far above horizontal down; upper arms
#: and thighs at most this far forward or back of the body's side plane; elbows and knees bent at
#: most this much; the two upper arms at most this far apart (``asymmetry``: rests are symmetric). A
#: fit outside is a fit gone wrong (forearms folded up into a pair of wings, arms raised into a hat,
#: one arm read on a character that has none): that limb (both arms, for an asymmetric pair) is read
#: as our rest instead (arm: T-pose; forearm or shin: straight on from its parent). The asymmetry
#: check came from the real suite (notebook 06: a ball on two legs read with one arm 31 degrees down
#: and the other at a T-pose, and our PMD 25.5 against 6.1); it changes no reading on the validation
#: pool, whose arms were read at most 4.7 degrees apart (``rest_estimate_speed.json``). The upper
#: arms' limit ("arm_sweep") was measured against 30, 45 and none on validation copies whose arms are
#: swept, and against reading the closest plausible start (``benchmarks/rest_arm_sweep.py``): none
#: passed its rule (a wider limit lets one wrong fit through; the plausible start turns T-posed copies).
PLAUSIBLE = {"arm_above": 15.0, "arm_sweep": 20.0, "sweep": 20.0, "bend": 45.0, "asymmetry": 15.0}


def plausible(prior, bones, directions, limits: dict | None = None) -> np.ndarray:
    """``directions`` (bones, 3) with every implausible limb put back to our rest: outside ``limits``
    (:data:`PLAUSIBLE` by default; "arm_sweep" is the upper arms' forward or backward limit, "sweep"
    the thighs')."""
    limits = PLAUSIBLE if limits is None else {**PLAUSIBLE, **limits}
    from zpt_lib.retarget import below_horizontal_degrees, skeleton_for

    child = skeleton_for(prior.config.joint_names).primary_child
    canonical = t_pose_directions(prior, bones)
    out = np.array(directions, np.float64)
    row = {b: k for k, (b, _) in enumerate(bones)}
    for side in ("Left", "Right"):
        arm, fore = row[f"{side}Arm"], row[f"{side}ForeArm"]
        if (below_horizontal_degrees(0.0, out[arm]) < -limits["arm_above"]
                or abs(_degrees_forward(out[arm])) > limits["arm_sweep"]):
            out[arm], out[fore] = canonical[arm], canonical[fore]
        thigh, shin = row[f"{side}UpLeg"], row[f"{side}Leg"]
        if abs(_degrees_forward(out[thigh])) > limits["sweep"]:
            out[thigh], out[shin] = canonical[thigh], canonical[shin]
        for upper in (f"{side}Arm", f"{side}UpLeg"):
            lower = row[child[upper]]
            if np.degrees(np.arccos(np.clip(out[row[upper]] @ out[lower], -1, 1))) > limits["bend"]:
                out[lower] = out[row[upper]]
    arms_below = [below_horizontal_degrees(0.0, out[row[f"{side}Arm"]]) for side in ("Left", "Right")]
    if abs(arms_below[0] - arms_below[1]) > limits["asymmetry"]:
        for name in ("LeftArm", "LeftForeArm", "RightArm", "RightForeArm"):
            out[row[name]] = canonical[row[name]]
    return out


def start_directions(prior, starts) -> np.ndarray:
    """Every start's limb-bone directions (S, bones, 3) as the mesh is stretched, unit length
    (``starts``: :attr:`RestEstimate.starts`; the bones of :func:`limb_bones`)."""
    import torch

    from zpt_lib.retarget import bone_directions

    bones, out = limb_bones(prior), []
    with torch.no_grad():
        for code, log_scale in zip(torch.as_tensor(starts["codes"]), torch.as_tensor(starts["log_scales"])):
            directions = bone_directions(prior, prior.decode(code[None]), bones)[0] * log_scale.exp()
            out.append(torch.nn.functional.normalize(directions, dim=-1).double().numpy())
    return np.stack(out)


def closest_plausible(prior, estimate: RestEstimate, limits: dict | None = None, limbs: str = REST_LIMBS) -> RestEstimate:
    """The estimate read from its closest start whose limbs :func:`plausible` keeps as they are (only
    the upper arms count unless ``limbs="all"``: the others are not read), instead of from the closest
    start outright; the estimate as it is when the closest is plausible, or when no start is. A fit
    can end closest with its arms where no rest has them (swept out of the side plane) while another
    start read the rest in a plausible place."""
    rows = [k for k, (b, _) in enumerate(estimate.bones) if limbs == "all" or b in ("LeftArm", "RightArm")]
    chamfers = np.asarray(estimate.starts["chamfers"])
    every = start_directions(prior, estimate.starts)
    for s in np.argsort(chamfers, kind="stable"):
        if np.allclose(plausible(prior, estimate.bones, every[s], limits)[rows], every[s][rows]):
            if s == int(chamfers.argmin()):
                return estimate
            return replace(estimate, code=np.asarray(estimate.starts["codes"][s]), directions=every[s],
                           chamfer=float(chamfers[s]))
    return estimate


def arms_only(prior, bones, directions, sweep: bool = True) -> np.ndarray:
    """Rest directions with only the upper arms kept: each forearm straight on from its upper arm,
    the legs as our T-pose's. ``sweep=False`` keeps only how far each upper arm hangs below
    horizontal, in the body's side plane (its forward or backward sweep dropped)."""
    canonical = t_pose_directions(prior, bones)
    out = canonical.copy()
    row = {b: k for k, (b, _) in enumerate(bones)}
    for side in ("Left", "Right"):
        arm = np.array(directions[row[f"{side}Arm"]], np.float64)
        if not sweep:
            arm[2] = 0.0
            arm /= np.linalg.norm(arm)
        out[row[f"{side}Arm"]] = out[row[f"{side}ForeArm"]] = arm
    return out


#: The upper arms' angles below horizontal a told rest may have (degrees): from as far above as a
#: read rest may be (:data:`PLAUSIBLE`'s "arm_above") to straight down.
TOLD_ARMS = (-PLAUSIBLE["arm_above"], 90.0)


def check_told_arms(arms: float) -> None:
    """Refuse an arm angle a rest cannot be told (:data:`TOLD_ARMS`), saying what may be told."""
    if not TOLD_ARMS[0] <= arms <= TOLD_ARMS[1]:
        raise ValueError(f"the upper arms' rest angle below horizontal is from {TOLD_ARMS[0]:g} to {TOLD_ARMS[1]:g} "
                         f"degrees (0: a T-pose, about 45: an A-pose), got {arms:g}")


def told_rest(estimate: RestEstimate, prior, arms: float) -> RestEstimate:
    """``estimate`` with the rest of its arms told instead of read: both upper arms ``arms`` degrees
    below horizontal in the body's side plane, each forearm straight on (what a user who knows how
    the character rests says, ``zpt transfer --rest-arms``); the legs as our T-pose's, as the
    estimate reads them, and the fit itself (code, starts, distance) kept, for the joint fit."""
    check_told_arms(arms)
    directions = t_pose_directions(prior, estimate.bones)
    row = {b: k for k, (b, _) in enumerate(estimate.bones)}
    for side, sign in (("Left", 1.0), ("Right", -1.0)):  # as rest_rotations lowers them
        directions[row[f"{side}Arm"]] = _axis_rotation("z", -sign * arms) @ directions[row[f"{side}Arm"]]
    return replace(estimate, directions=arms_only(prior, estimate.bones, directions))


def _kept_rows(optimiser, params, rows):
    """A new Adam over only ``rows`` of each of ``params`` (tensors whose first axis is the start),
    its moments and step count carried over: those rows go on exactly as they would have."""
    import torch

    kept = [p.detach()[rows].clone().requires_grad_(True) for p in params]
    alone = torch.optim.Adam(kept, **{k: optimiser.defaults[k] for k in ("lr", "betas", "eps")})
    for old, new in zip(params, kept):
        state = optimiser.state[old]
        alone.state[new] = {"step": state["step"].clone(), "exp_avg": state["exp_avg"][rows].clone(),
                            "exp_avg_sq": state["exp_avg_sq"][rows].clone()}
    return alone, kept


def fit_samples(vertices, faces, driving_body, points: int, seed: int):
    """What a fit of the driving body to a mesh compares: ``points`` surface samples of the mesh
    (torch, and a k-d tree of them), and as many of the body with their skin weights (torch)."""
    import torch
    from scipy.spatial import cKDTree

    from zpt_lib.geometry import points_on_surface, sample_surface

    rng = np.random.default_rng(seed)
    target = torch.as_tensor(sample_surface(vertices, faces, points, rng)[0], dtype=torch.float32)
    # skinning is linear, so the body's surface samples are skinned as points of their own: each
    # with its corners' weights blended by its barycentric coordinates (a fraction of the body's cost)
    body_points, face_index, barycentric = sample_surface(driving_body.vertices, driving_body.faces, points, rng)
    weights = points_on_surface(driving_body.skin_weights, driving_body.faces, face_index, barycentric)
    return (target, cKDTree(target.numpy()), torch.as_tensor(body_points, dtype=torch.float32),
            torch.as_tensor(weights))


def _fit_rest(vertices, faces, driving_body, prior, steps, points, lr, w_code, seed, starts, race) -> RestEstimate:
    import torch

    from zpt_lib.prior import encode
    from zpt_lib.skeleton import lbs

    target, target_tree, body_points, weights = fit_samples(vertices, faces, driving_body, points, seed)
    names = prior.config.joint_names
    start = torch.as_tensor(encode(prior, np.stack([rest_rotations(names, arms) for arms in starts])))
    code = start.clone().requires_grad_(True)
    log_scale = torch.zeros(len(starts), 1, 3, requires_grad=True)
    shift = torch.zeros(len(starts), 1, 3, requires_grad=True)
    optimiser = torch.optim.Adam([code, log_scale, shift], lr=lr)  # per-element steps: the starts stay independent
    for step in range(steps + 1):
        if step == race and len(start) > 1:
            keep = chamfers.argmin(keepdim=True)  # the closest start so far goes on alone, as it would have
            optimiser, (code, log_scale, shift) = _kept_rows(optimiser, [code, log_scale, shift], keep)
            start = start[keep]
        posed, _ = lbs(body_points, weights, prior.decode(code), driving_body.rig_joints, driving_body.rig_parents)
        posed = posed * log_scale.exp() + shift
        chamfers = torch.stack([symmetric_chamfer(p, target, target_tree) for p in posed])
        if step == steps:  # the final fits' distances, no step after them
            break
        optimiser.zero_grad()
        (chamfers.sum() + w_code * (code - start).pow(2).sum()).backward()
        optimiser.step()
    best = int(chamfers.argmin())
    kept = {"codes": code, "log_scales": log_scale[:, 0], "shifts": shift[:, 0], "chamfers": chamfers}
    kept = {k: v.detach().numpy().copy() for k, v in kept.items()}
    directions = start_directions(prior, {k: kept[k][best:best + 1] for k in ("codes", "log_scales")})[0]
    return RestEstimate(kept["codes"][best], limb_bones(prior), directions, float(kept["chamfers"][best]),
                        starts=kept)


def turned_limbs(prior, bones, rest_directions, t_pose_degrees: float = 0.0) -> dict:
    """{joint index: the rotation (3, 3) that turns our T-pose bone onto the rest's} for each limb
    whose rest is a pose (T or A arms, a stance: :func:`zpt_lib.retarget.rest_is_a_pose`) and
    lies more than ``t_pose_degrees`` from ours."""
    from zpt_lib.retarget import rest_is_a_pose, skeleton_for
    from zpt_lib.skeleton import rotation_between

    names = prior.config.joint_names
    limbs = skeleton_for(names).limb_joints
    canonical = t_pose_directions(prior, bones)
    rest_directions = np.asarray(rest_directions, np.float64)
    turn = {}
    for k, (b, _) in enumerate(bones):
        off = np.degrees(np.arccos(np.clip(canonical[k] @ rest_directions[k], -1.0, 1.0)))
        if b in limbs and rest_is_a_pose(b, rest_directions[k]) and off > max(t_pose_degrees, 0.1):  # not float noise
            turn[names.index(b)] = rotation_between(canonical[k], rest_directions[k])
    return turn


def rest_world_rotations(prior, bones, rest_directions, t_pose_degrees: float = 0.0) -> np.ndarray:
    """The world rotation (J, 3, 3) of each joint of a rest whose ``bones`` point along
    ``rest_directions``, from our T-pose: the turn of :func:`turned_limbs` for the limbs it turns,
    every other joint as its parent."""
    turn = turned_limbs(prior, bones, rest_directions, t_pose_degrees)
    world = []
    for j, p in enumerate(prior.config.parents):  # parents first
        world.append(turn.get(j, world[p] if p >= 0 else np.eye(3)))
    return np.stack(world)


def relative_to_rest(rotations, prior, bones, rest_directions, t_pose_degrees: float = 0.0):
    """Local rotations (T, J, 3, 3) that put every bone where ``rotations`` put it from our T-pose,
    starting from a rest whose ``bones`` point along ``rest_directions`` (bones, 3): world rotation
    W_j Q_j^T, where Q_j turns our rest bone onto the rest's for the limbs of :func:`turned_limbs`,
    and every other joint turns as its parent."""
    import torch

    parents = prior.config.parents
    Q = torch.as_tensor(rest_world_rotations(prior, bones, rest_directions, t_pose_degrees), dtype=rotations.dtype)
    world = [None] * len(parents)
    local = torch.empty_like(rotations)
    for j, p in enumerate(parents):  # parents first
        world[j] = rotations[:, j] if p < 0 else world[p] @ rotations[:, j]
    new_world = [w @ Q[j].T for j, w in enumerate(world)]
    for j, p in enumerate(parents):
        local[:, j] = new_world[j] if p < 0 else new_world[p].transpose(-1, -2) @ new_world[j]
    return local


#: Steps of the fit that finds the rest-relative codes: from the absolute codes (a rest near a
#: T-pose needs little change), to every bone's direction and rotation, as ``code_from_motion``
#: refines a clip's.
REFINE_STEPS = 100


def codes_relative_to_rest(prior, codes, bones, rest_directions, t_pose_degrees: float = 0.0) -> np.ndarray:
    """Pose codes (T, latent) of the codes' poses taken relative to a rest (:func:`relative_to_rest`),
    fitted from the codes themselves (:func:`zpt_lib.retarget.code_from_rotations`). The codes come back
    as they are when no limb is turned (a T-posed rest)."""
    import torch

    from zpt_lib.retarget import code_from_rotations

    codes = np.asarray(codes, np.float32).reshape(-1, prior.config.latent_dim)
    if not turned_limbs(prior, bones, rest_directions, t_pose_degrees):
        return codes
    with torch.no_grad():
        rotations = prior.decode(torch.as_tensor(codes)).double()
    relative = relative_to_rest(rotations, prior, bones, rest_directions, t_pose_degrees).float().numpy()
    return code_from_rotations(prior, relative, refine_steps=REFINE_STEPS, init=codes)
