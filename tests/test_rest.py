"""Rest poses as they come: the rest estimated from a bare mesh, and poses taken relative to it."""

import numpy as np
import pytest

from zpt_lib import rest as R


@pytest.fixture(scope="module")
def models():
    from zpt_lib.pipeline import load_models

    return load_models()


def _rested(body, names, arms: float):
    """The body posed by its own rig into a rest with the upper arms ``arms`` below horizontal."""
    from zpt_lib.skeleton import pose_character

    return pose_character(body, R.rest_rotations(names, arms=arms))


@pytest.mark.parametrize("arms", [0.0, 45.0])
def test_the_rest_of_a_held_out_body_is_read_off_its_mesh(bodies, models, arms):
    """A validation body (not the driving body) resting in a T-pose or an A-pose: the estimate's
    upper arms lie within 12 degrees of the truth on both sides, and only an A-pose has limbs turned."""
    body = bodies[-1]
    names = models.prior.config.joint_names
    estimate = R.estimate_rest(_rested(body, names, arms), body.faces, models.driving_body, models.prior, cache=False)
    angles = estimate.upper_arm_degrees()
    assert set(angles) == {"Left", "Right"}
    for side, angle in angles.items():
        assert abs(angle - arms) < 12.0, (side, angle)
    turned = R.RestEstimate(estimate.code, estimate.bones, estimate.directions, estimate.chamfer,
                            R.T_POSE_DEGREES).turned(models.prior)
    assert ("LeftArm" in turned and "RightArm" in turned) == (arms > 0)


def test_a_pose_taken_relative_to_a_known_rest_puts_every_joint_where_the_pose_does(models):
    """Our skeleton rested with the arms 40 degrees down, the elbows, hips and knees bent: posed from
    there by the rest-relative rotations, its joints land where the absolute pose puts them from our
    T-pose (forward kinematics, exact up to float error) up to the hands and feet."""
    import torch

    from zpt_lib.retarget import bone_directions
    from zpt_lib.skeleton import forward_kinematics

    prior = models.prior
    names, parents = prior.config.joint_names, prior.config.parents
    rest = torch.as_tensor(R.rest_rotations(names, arms=40, elbows=15, thighs=8, knees=10))[None]
    bones = R.limb_bones(prior)
    directions = bone_directions(prior, rest.float(), bones)[0].double().numpy()
    pose = prior.decode(torch.as_tensor(np.random.default_rng(1).normal(0, 1, (4, prior.config.latent_dim)),
                                        dtype=torch.float32)).double()
    t_pose_joints = torch.as_tensor(np.asarray(prior.mean_rest_joints, np.float64))
    rested_joints, _ = forward_kinematics(rest, t_pose_joints, parents)
    target, _ = forward_kinematics(pose, t_pose_joints, parents)
    relative = R.relative_to_rest(pose, prior, bones, directions)
    moved, _ = forward_kinematics(relative, rested_joints[0], parents)
    # up to the hands and feet: below them (fingers, toes) the rest's twist about each bone counts,
    # and a rest given as bone directions has none
    check = [j for j, n in enumerate(names) if not any(k in n for k in ("Finger", "Thumb", "Toe"))]
    assert torch.allclose(moved[:, check], target[:, check], atol=1e-5)
    assert not torch.allclose(forward_kinematics(pose, rested_joints[0], parents)[0][:, check], target[:, check],
                              atol=1e-2)  # the pose itself, applied from that rest, misses


def test_codes_come_back_unchanged_from_a_t_posed_rest(models):
    """No limb turned (the rest is our T-pose, or within the threshold of it): the codes are returned
    as they are, not re-encoded (the encoder alone would move them)."""
    import torch

    from zpt_lib.retarget import bone_directions

    prior = models.prior
    bones = R.limb_bones(prior)
    t_pose = bone_directions(prior, torch.eye(3).expand(1, prior.n_joints, 3, 3), bones)[0].double().numpy()
    codes = np.random.default_rng(2).normal(0, 1, (3, prior.config.latent_dim)).astype(np.float32)
    assert np.array_equal(R.codes_relative_to_rest(prior, codes, bones, t_pose), codes)
    slightly = bone_directions(prior, torch.as_tensor(R.rest_rotations(prior.config.joint_names, arms=10))[None].float(),
                               bones)[0].double().numpy()
    assert np.array_equal(R.codes_relative_to_rest(prior, codes, bones, slightly, t_pose_degrees=15.0), codes)
    assert not np.allclose(R.codes_relative_to_rest(prior, codes, bones, slightly), codes)


def test_a_wrong_rest_choice_is_an_error_before_any_fit(models):
    from zpt_lib.character import Character
    from zpt_lib.pipeline import prepare

    with pytest.raises(ValueError, match="rest must be one of"):
        prepare(Character(np.eye(3, dtype=np.float32), np.array([[0, 1, 2]])), models, rest="A-pose")


def _directions(prior, rotations, bones):
    import torch

    from zpt_lib.retarget import bone_directions

    return bone_directions(prior, torch.as_tensor(rotations)[None].float(), bones)[0].double().numpy()


def test_an_implausible_rest_limb_is_put_back_to_our_rest(models):
    """A fit gone wrong (the left forearm folded up 120 degrees) is read as our rest there: straight
    on from its upper arm; the A-pose's arms and a slightly bent knee are kept."""
    prior = models.prior
    names, bones = prior.config.joint_names, R.limb_bones(prior)
    row = {b: k for k, (b, _) in enumerate(bones)}
    rotations = R.rest_rotations(names, arms=40, knees=10)
    rotations[names.index("LeftForeArm")] = R._axis_rotation("z", 120)  # folded up over the shoulder
    directions = _directions(prior, rotations, bones)
    kept = R.plausible(prior, bones, directions)
    for arm in ("LeftArm", "RightArm", "RightForeArm"):  # the A-pose arms stay
        assert np.allclose(kept[row[arm]], directions[row[arm]])
    assert np.allclose(kept[row["LeftForeArm"]], directions[row["LeftArm"]])  # straight on from its upper arm
    assert np.allclose(kept[row["LeftLeg"]], directions[row["LeftLeg"]])  # a 10 degree knee is a rest


def test_an_arm_read_apart_from_the_other_puts_both_back_to_our_rest(models):
    """Rests are symmetric: the right arm raised 40 degrees (implausible, back to a T-pose) leaves
    it 40 degrees from the left one, and one arm 31 degrees down with the other at a T-pose (what
    the fit read on a ball on two legs): both arms are read as our T-pose."""
    prior = models.prior
    names, bones = prior.config.joint_names, R.limb_bones(prior)
    row = {b: k for k, (b, _) in enumerate(bones)}
    canonical = R.t_pose_directions(prior, bones)
    raised = R.rest_rotations(names, arms=40)
    raised[names.index("RightArm")] = R._axis_rotation("z", -40)  # the right arm raised, not lowered
    one_sided = R.rest_rotations(names)
    one_sided[names.index("LeftArm")] = R._axis_rotation("z", -31)
    for rotations in (raised, one_sided):
        kept = R.plausible(prior, bones, _directions(prior, rotations, bones))
        for arm in ("LeftArm", "LeftForeArm", "RightArm", "RightForeArm"):
            assert np.allclose(kept[row[arm]], canonical[row[arm]])
    level = R.rest_rotations(names, arms=30)
    level[names.index("LeftArm")] = R._axis_rotation("z", -40)  # 40 and 30 down: within the margin, kept
    directions = _directions(prior, level, bones)
    assert np.allclose(R.plausible(prior, bones, directions), directions)


def test_a_swept_rest_turns_the_lowered_arms_forward_or_back_and_no_sweep_changes_nothing(models):
    """``rest_rotations(sweep=...)``: both upper arms keep hanging ``arms`` below horizontal and turn
    forward (+z) for a positive sweep, back for a negative one, by the same angle on both sides; no
    sweep gives the very matrices of before."""
    from zpt_lib.retarget import below_horizontal_degrees

    prior = models.prior
    names, bones = prior.config.joint_names, R.limb_bones(prior)
    row = {b: k for k, (b, _) in enumerate(bones)}
    assert np.array_equal(R.rest_rotations(names, arms=50, sweep=0.0), R.rest_rotations(names, arms=50))
    for sweep in (30.0, -30.0):
        directions = _directions(prior, R.rest_rotations(names, arms=50, sweep=sweep), bones)
        for side in ("LeftArm", "RightArm"):
            d = directions[row[side]]
            assert below_horizontal_degrees(0.0, d) == pytest.approx(50.0, abs=1e-3)
            # turned about the vertical by `sweep`: the arm's forward share is cos(50) sin(sweep)
            assert d[2] == pytest.approx(np.cos(np.radians(50)) * np.sin(np.radians(sweep)), abs=1e-4)


def test_the_arm_sweep_limit_decides_whether_a_swept_arm_is_read(models):
    """Arms 50 degrees down and swept back until 25 degrees out of the side plane: past today's
    20-degree limit both are read as our T-pose; under a 30-degree limit (``limits``) they are kept.
    The thighs' limit is its own: a 25-degree thigh still goes back under the wider arm limit."""
    prior = models.prior
    names, bones = prior.config.joint_names, R.limb_bones(prior)
    row = {b: k for k, (b, _) in enumerate(bones)}
    sweep = -np.degrees(np.arcsin(np.sin(np.radians(25)) / np.cos(np.radians(50))))  # 25 out of the plane
    rotations = R.rest_rotations(names, arms=50, sweep=sweep)
    rotations[names.index("LeftUpLeg")] = R._axis_rotation("x", -25)  # the left thigh 25 degrees forward
    directions = _directions(prior, rotations, bones)
    canonical = R.t_pose_directions(prior, bones)
    default, wider = R.plausible(prior, bones, directions), R.plausible(prior, bones, directions, {"arm_sweep": 30.0})
    for arm in ("LeftArm", "RightArm"):
        assert np.allclose(default[row[arm]], canonical[row[arm]])
        assert np.allclose(wider[row[arm]], directions[row[arm]])
    assert np.allclose(wider[row["LeftUpLeg"]], canonical[row["LeftUpLeg"]])


def test_the_closest_plausible_start_is_read_when_the_closest_is_not(models):
    """Two starts' fits: the closer one with both arms swept far forward (no rest), the other with
    its arms 40 degrees down. ``closest_plausible`` reads the second (its code, its distance); with the
    closer one plausible it hands the estimate back as it was."""
    from zpt_lib.prior import encode

    prior = models.prior
    names, bones = prior.config.joint_names, R.limb_bones(prior)
    rotations = np.stack([R.rest_rotations(names, arms=40, sweep=60), R.rest_rotations(names, arms=40)])
    starts = {"codes": np.asarray(encode(prior, rotations), np.float32), "log_scales": np.zeros((2, 3), np.float32),
              "shifts": np.zeros((2, 3), np.float32), "chamfers": np.array([0.05, 0.06], np.float32)}
    every = R.start_directions(prior, starts)
    assert abs(np.degrees(np.arcsin(every[0][bones.index(("LeftArm", dict(bones)["LeftArm"]))][2]))) > 20  # past the limit
    estimate = R.RestEstimate(starts["codes"][0], bones, every[0], 0.05, starts=starts)
    read = R.closest_plausible(prior, estimate)
    assert read.chamfer == pytest.approx(0.06) and np.array_equal(read.code, starts["codes"][1])
    assert read.upper_arm_degrees()["Left"] == pytest.approx(40.0, abs=5.0)
    level = R.RestEstimate(starts["codes"][1], bones, every[1], 0.06,
                           starts={**starts, "chamfers": np.array([0.07, 0.06], np.float32)})
    assert R.closest_plausible(prior, level) is level


def test_rows_kept_from_an_adam_run_go_on_exactly_as_they_would_have():
    """Three independent fits in one Adam run; after 5 steps one row goes on alone (the rest
    estimate's race, ``REST_RACE``): its next 10 steps are the ones it takes in the full run."""
    import torch

    targets = torch.tensor([[1.0, -2.0], [0.5, 3.0], [-1.0, 0.0]])

    def loss(x, t):  # separable over the rows, as the starts' chamfer distances are
        return ((x - t) ** 2 * torch.tensor([1.0, 4.0])).sum() + x.pow(4).sum()

    x = torch.zeros(3, 2, requires_grad=True)
    full = torch.optim.Adam([x], lr=0.1)
    trajectory = []
    for step in range(15):
        full.zero_grad()
        loss(x, targets).backward()
        full.step()
        trajectory.append(x.detach().clone())
    y = torch.zeros(3, 2, requires_grad=True)
    opt = torch.optim.Adam([y], lr=0.1)
    for step in range(5):
        opt.zero_grad()
        loss(y, targets).backward()
        opt.step()
    keep = torch.tensor([1])
    opt, (alone,) = R._kept_rows(opt, [y], keep)
    for step in range(5, 15):
        opt.zero_grad()
        loss(alone, targets[keep]).backward()
        opt.step()
        assert torch.allclose(alone.detach(), trajectory[step][keep], atol=1e-6), step


def test_a_race_between_the_starts_ends_on_the_fit_the_full_run_keeps(bodies, models):
    """A held-out body in an A-pose: with only the closest start going on after 10 steps, the rest
    read is the one all three starts run to the end read (the same start wins here), up to float
    rounding: batched and single fits round differently, and a near tie in a nearest-point query
    can then go the other way (about 0.01 degree here)."""
    body = bodies[-1]
    names = models.prior.config.joint_names
    vertices = _rested(body, names, 45.0)
    full = R.estimate_rest(vertices, body.faces, models.driving_body, models.prior, steps=30, cache=False, race=None)
    raced = R.estimate_rest(vertices, body.faces, models.driving_body, models.prior, steps=30, cache=False, race=10)
    np.testing.assert_allclose(raced.directions, full.directions, atol=2e-3)
    assert abs(raced.chamfer - full.chamfer) < 1e-3 * full.chamfer


def test_arms_read_in_the_side_plane_keep_only_how_far_they_hang(models):
    """``arms_only(..., sweep=False)``: an upper arm read 18 degrees swept back and level is read
    as level in the side plane (a T-pose arm); one hanging 45 degrees down and swept forward keeps
    its 45 degrees. The forearms follow their upper arms either way."""
    prior = models.prior
    bones = R.limb_bones(prior)
    row = {b: k for k, (b, _) in enumerate(bones)}
    directions = R.t_pose_directions(prior, bones)
    swept_back = np.array([np.cos(np.radians(18)), 0.0, -np.sin(np.radians(18))])
    down_forward = np.array([-np.cos(np.radians(45)), -np.sin(np.radians(45)), 0.3])
    directions[row["LeftArm"]] = swept_back
    directions[row["RightArm"]] = down_forward / np.linalg.norm(down_forward)
    side = R.arms_only(prior, bones, directions, sweep=False)
    np.testing.assert_allclose(side[row["LeftArm"]], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(side[row["RightArm"]], [-np.sqrt(0.5), -np.sqrt(0.5), 0.0], atol=1e-12)
    np.testing.assert_allclose(side[row["LeftForeArm"]], side[row["LeftArm"]])
    kept = R.arms_only(prior, bones, directions)
    np.testing.assert_allclose(kept[row["LeftArm"]], swept_back)
    turned = R.turned_limbs(prior, bones, side, R.T_POSE_DEGREES)
    assert prior.config.joint_names.index("LeftArm") not in turned
    assert prior.config.joint_names.index("RightArm") in turned



@pytest.mark.parametrize("no_human_rest", ["estimate", None])
def test_a_human_body_fits_a_human_and_not_a_four_legged_character(bodies, models, no_human_rest):
    """The rest fit's distance tells a human from a mesh no human body covers: a held-out body is within
    :data:`zpt_lib.rest.HUMAN_FIT_CHAMFER`, a hippo handed to the human models is not, and ``prepare``
    says so; by default (``NO_HUMAN_REST = "t-pose"``) it then reads the rest as our T-pose (poses
    absolute), keeps the decoder's parts for ``parts="auto"`` and says which rest was asked for;
    ``no_human_rest="estimate"`` (``zpt transfer --human``) reads the rest all the same."""
    from data_gen import quadrupeds
    from zpt_lib import pipeline
    from zpt_lib.character import Character

    body = bodies[-1]
    assert R.fits_a_human(R.estimate_rest(body.vertices, body.faces, models.driving_body, models.prior, cache=False))
    seed = quadrupeds.quadruped_pool_seeds("validation", 1)[0]
    hippo = quadrupeds.make_quadruped(quadrupeds.sample_quadruped_params(seed, "validation"), "hippo")
    assert pipeline.NO_HUMAN_REST == "t-pose"
    ready = pipeline.prepare(Character(hippo.vertices, hippo.faces, name="hippo"), models, parts="auto",
                             no_human_rest=no_human_rest)
    assert ready.meta["fits_a_human"] is False and ready.meta["human_fit"] > R.HUMAN_FIT_CHAMFER
    words = ready.rest_in_words(models.prior)
    assert "no human body fits this mesh" in words
    codes = np.random.default_rng(3).normal(0, 1, (2, models.prior.config.latent_dim)).astype(np.float32)
    if no_human_rest is None:
        assert ready.rest is None and ready.meta["parts"] == "decoder"
        assert ready.meta["rest"] == "t-pose" and ready.meta["rest_asked"] == "estimate"
        assert np.array_equal(ready.pose_codes(codes, models.prior), codes)
        assert words.startswith("rest: read as a T-pose") and "--human" in words
    else:
        assert ready.rest is not None and ready.meta["rest"] == "estimate" and "rest_asked" not in ready.meta
        assert words.startswith("rest: estimated, upper arms") and "; but no human body fits" in words
        assert "--human" not in words
    with pytest.raises(ValueError, match="no_human_rest"):
        pipeline.prepare(Character(hippo.vertices, hippo.faces, name="hippo"), models, no_human_rest="skip")


def test_a_told_rest_turns_the_arms_it_is_told(bodies, models):
    """``told_rest`` puts both upper arms the told angle below horizontal in the side plane, the
    forearms straight on and the legs at our T-pose, and keeps the fit; ``prepare(..., rest_arms=)``
    takes poses relative to it and says it was told; a told angle out of range, or beside another
    rest, is refused before any fit."""
    from zpt_lib import pipeline

    body = bodies[-1]
    estimate = R.estimate_rest(body.vertices, body.faces, models.driving_body, models.prior, cache=False)
    told = R.told_rest(estimate, models.prior, 50.0)
    arms = told.upper_arm_degrees()
    assert arms["Left"] == pytest.approx(50.0, abs=1e-6) and arms["Right"] == pytest.approx(50.0, abs=1e-6)
    row = {b: k for k, (b, _) in enumerate(told.bones)}
    canonical = R.t_pose_directions(models.prior, told.bones)
    for side in ("Left", "Right"):
        np.testing.assert_allclose(told.directions[row[f"{side}ForeArm"]], told.directions[row[f"{side}Arm"]])
        assert abs(told.directions[row[f"{side}Arm"]][2]) < 1e-12  # in the body's side plane
        for leg in ("UpLeg", "Leg"):
            np.testing.assert_allclose(told.directions[row[f"{side}{leg}"]], canonical[row[f"{side}{leg}"]])
    assert told.chamfer == estimate.chamfer and told.code is estimate.code
    assert set(told.turned(models.prior)) == {"LeftArm", "LeftForeArm", "RightArm", "RightForeArm"}
    with pytest.raises(ValueError, match="from -15 to 90"):
        R.told_rest(estimate, models.prior, 120.0)

    ready = pipeline.prepare(body, models, rest_arms=50.0)
    assert ready.meta["rest_arms"] == 50.0 and ready.rest.upper_arm_degrees()["Left"] == pytest.approx(50.0)
    assert ready.rest_in_words(models.prior).startswith("rest: told, upper arms 50 / 50 degrees below horizontal")
    codes = np.random.default_rng(4).normal(0, 1, (2, models.prior.config.latent_dim)).astype(np.float32)
    np.testing.assert_allclose(ready.pose_codes(codes, models.prior), told.relative_codes(models.prior, codes))
    read = pipeline.prepare(body, models)  # the joints are fitted with the body at the told rest, not the read one
    assert np.abs(ready.joint_fit.joints - read.joint_fit.joints).max() > 0.01
    for wrong, said in (({"rest": "t-pose", "rest_arms": 30.0}, "needs rest='estimate'"), ({"rest_arms": -40.0}, "from -15 to 90")):
        with pytest.raises(ValueError, match=said):
            pipeline.prepare(body, models, **wrong)


def test_the_estimated_rest_chooses_the_models_that_read_a_character_at_its_own_rest(bodies, models):
    """``prepare(route=True)``: a held-out body resting with its arms 45 degrees down has its limbs
    turned, so its code and features are fitted again by the rested models (``checkpoints/rested``),
    which :func:`zpt_lib.pipeline.transfer` then poses it with; at its T-pose, or read as one, or with
    no rested models beside the given ones, the given models do it all, as without ``route``."""
    from dataclasses import replace

    from zpt_lib import pipeline
    from zpt_lib.character import Character

    body = bodies[-1]
    rested = pipeline.rested_models(models)
    assert rested is not None and rested.folder.name == pipeline.RESTED_FOLDER and rested.shape is not models.shape
    a_posed = Character(_rested(body, models.prior.config.joint_names, 45.0), body.faces, name="a_posed")
    ready = pipeline.prepare(a_posed, models, route=True)
    assert ready.meta["models"] == "rested" and ready.models is rested
    assert pipeline.models_of(ready, models) is rested
    plain = pipeline.prepare(a_posed, models)  # route=False: the default (pipeline.ROUTE)
    assert plain.meta["models"] == "given" and plain.models is None
    assert ready.meta["routable"] and plain.meta["routable"]  # said even where route is not asked for
    assert not np.array_equal(ready.code, plain.code)  # fitted by another decoder
    code = np.zeros((1, models.prior.config.latent_dim), np.float32)
    posed = pipeline.transfer(ready, code, ttt=False, models=models, frame="normalised")
    assert posed.shape == (1, *a_posed.vertices.shape) and np.isfinite(posed).all()
    for character, kwargs in ((body, {}), (a_posed, {"rest": "t-pose"})):
        given = pipeline.prepare(character, models, route=True, **kwargs)
        assert given.meta["models"] == "given" and given.models is None and not given.meta["routable"]
    elsewhere = replace(models, folder=models.folder / "nowhere")
    assert pipeline.rested_models(elsewhere) is None
    nowhere = pipeline.prepare(a_posed, elsewhere, route=True)
    assert nowhere.meta["models"] == "given" and not nowhere.meta["routable"]
