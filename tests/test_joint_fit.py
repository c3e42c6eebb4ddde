"""The character's joints fitted on its surface (zpt_lib.joint_fit)."""

import numpy as np
import pytest

from zpt_lib import joint_fit as JF


@pytest.fixture(scope="module")
def models():
    from zpt_lib.pipeline import load_models

    return load_models()


@pytest.fixture(scope="module")
def held_out(bodies, models):
    """A validation body (not the driving body) at its T-pose rest, and its rest estimate."""
    from zpt_lib.rest import estimate_rest

    body = bodies[-1]
    return body, estimate_rest(body.vertices, body.faces, models.driving_body, models.prior, cache=False)


def test_mirrored_names():
    assert JF.mirrored("LeftForeArm") == "RightForeArm" and JF.mirrored("RightHand") == "LeftHand"
    assert JF.mirrored("LHipJoint") == "RHipJoint" and JF.mirrored("RThumb") == "LThumb"
    assert JF.mirrored("Spine1") == "Spine1"


def test_each_segment_points_to_its_primary_child(models):
    body, names = models.driving_body, models.prior.config.joint_names
    directions = JF.segment_directions(np.asarray(body.rig_joints), names, body.rig_parents)
    joints, index = np.asarray(body.rig_joints), {n: i for i, n in enumerate(names)}
    for joint, child in (("LeftArm", "LeftForeArm"), ("Hips", "LowerBack"), ("RightUpLeg", "RightLeg")):
        towards = joints[index[child]] - joints[index[joint]]
        assert np.allclose(directions[index[joint]], towards / np.linalg.norm(towards), atol=1e-6)
    assert np.allclose(np.linalg.norm(directions, axis=1), 1.0)


def test_reproportioning_scales_a_segment_about_its_joint_and_carries_its_children():
    """A chain root -> a -> b along +y: the a segment made 2x as long and 3x as thick moves b twice as
    far from a, a point on the a segment's axis twice as far up it and one beside it 3x as far out;
    unit scales change nothing."""
    import torch

    joints = torch.tensor([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]])
    parents = [-1, 0, 1]
    directions = torch.tensor([[0.0, 1.0, 0.0]] * 3)
    points = torch.tensor([[0.0, 1.5, 0.0], [0.2, 1.0, 0.0]])
    weights = torch.tensor([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    ones = torch.ones(1, 3)
    same, same_joints = JF.reproportioned(points, weights, joints, parents, directions, ones, ones)
    assert torch.allclose(same[0], points) and torch.allclose(same_joints[0], joints)
    lengths, thicknesses = ones.clone(), ones.clone()
    lengths[0, 1], thicknesses[0, 1] = 2.0, 3.0
    moved, moved_joints = JF.reproportioned(points, weights, joints, parents, directions, lengths, thicknesses)
    assert torch.allclose(moved_joints[0, 2], torch.tensor([0.0, 3.0, 0.0]))
    assert torch.allclose(moved[0], torch.tensor([[0.0, 2.0, 0.0], [0.6, 1.0, 0.0]]))


def test_a_far_off_field_joint_is_let_go_and_the_others_are_kept(held_out, models):
    """Given the body's own joints with one elbow put 0.25 (a quarter of the height) off, the fit
    brings that elbow back near the truth and leaves the other joints near where they were."""
    body, estimate = held_out
    names = models.prior.config.joint_names
    elbow = names.index("LeftForeArm")
    given = body.joints.astype(np.float32).copy()
    given[elbow] += (0.0, 0.25, 0.0)
    fitted = JF.fit_joints(body.vertices, body.faces, models.driving_body, models.prior, estimate, given, cache=False)
    error = np.linalg.norm(fitted.joints - body.joints, axis=1)
    assert error[elbow] < 0.05, error[elbow]
    assert np.delete(error, elbow).mean() < 0.02, np.delete(error, elbow).mean()
    assert fitted.joints.shape == (len(names), 3) and np.all(fitted.lengths > 0) and fitted.chamfer < 0.05


def test_the_fit_is_cached_and_deterministic(held_out, models, tmp_path, monkeypatch):
    monkeypatch.setenv("ZPT_CACHE_DIR", str(tmp_path))
    body, estimate = held_out
    given = body.joints.astype(np.float32)
    first = JF.fit_joints(body.vertices, body.faces, models.driving_body, models.prior, estimate, given, steps=10)
    assert len(list((tmp_path / "joint_fits").glob("*.npz"))) == 1
    again = JF.fit_joints(body.vertices, body.faces, models.driving_body, models.prior, estimate, given, steps=10)
    fresh = JF.fit_joints(body.vertices, body.faces, models.driving_body, models.prior, estimate, given, steps=10,
                          cache=False)
    assert np.array_equal(first.joints, again.joints) and np.array_equal(first.joints, fresh.joints)
    with pytest.raises(ValueError, match="unknown joint-fit settings"):
        JF.fit_joints(body.vertices, body.faces, models.driving_body, models.prior, estimate, given, stepz=10)
    with pytest.raises(ValueError, match="pose must be"):  # before any cached fit is read
        JF.fit_joints(body.vertices, body.faces, models.driving_body, models.prior, estimate, given, pose="loose")


def test_prepare_puts_the_fitted_joints_in_and_can_keep_the_fields(bodies, models):
    from zpt_lib.character import Character
    from zpt_lib.pipeline import prepare

    body = bodies[-1]
    bare = Character(body.vertices, body.faces, name="held-out body")
    fitted, field = prepare(bare, models), prepare(bare, models, joints="field")
    assert fitted.meta["joints"] == "fit" and field.meta["joints"] == "field"
    assert not np.allclose(fitted.subject.joints.numpy(), field.subject.joints.numpy())
    assert np.array_equal(fitted.subject.features.numpy(), field.subject.features.numpy())
    with pytest.raises(ValueError, match="joints must be one of"):
        prepare(bare, models, joints="rig")
    assert fitted.meta["weights"] == "field" and fitted.subject.carried_weights is None  # the default: M's
    carried = prepare(bare, models, weights="carried")
    assert (carried.meta["joints"], carried.meta["weights"]) == ("fit", "carried")
    assert carried.subject.carried_weights.shape == (len(body.vertices), models.prior.n_joints)
    heat = prepare(bare, models, weights="heat")  # bone heat's from the fitted joints, a share of them
    assert heat.meta["weights"] == "heat" and heat.subject.carried_weights.shape == carried.subject.carried_weights.shape
    assert np.allclose(heat.subject.carried_share, JF.HEAT_WEIGHTS["share"])
    assert np.array_equal(heat.subject.joints.numpy(), fitted.subject.joints.numpy())
    no_body = prepare(bare, models, joints="field", weights="carried")  # no fitted body: nothing carried
    assert no_body.meta["weights"] == "field" and no_body.subject.carried_weights is None
    with pytest.raises(ValueError, match="weights must be one of"):
        prepare(bare, models, weights="rig")


def test_prepare_can_read_the_parts_off_the_fitted_joints(bodies, models):
    """``parts="bones"``: the parts most likely under both the decoder and bone heat on the fitted
    joints, in the subject (test-time training's volume term) and the result alike; M's features and
    the joints are untouched. It needs fitted joints."""
    from zpt_lib.character import Character
    from zpt_lib.parts import parts_trusting_bones, parts_with_bones
    from zpt_lib.pipeline import decoder_part_probabilities, load_models, prepare

    body = bodies[-1]
    bare = Character(body.vertices, body.faces, name="held-out body")
    decoder, bones = prepare(bare, models), prepare(bare, models, parts="bones")
    assert decoder.meta["parts"] == "decoder" and bones.meta["parts"] == "bones"
    heat = JF.heat_weights(body.vertices, body.faces, bones.joint_fit.joints, models.prior.config.parents, visible=True)
    expected = parts_with_bones(decoder_part_probabilities(decoder.subject, models), heat,
                                models.prior.config.joint_names)
    assert np.array_equal(decoder_part_probabilities(decoder.subject, models).argmax(1), decoder.parts)
    assert np.array_equal(bones.parts, expected) and np.array_equal(bones.subject.parts, expected)
    assert np.array_equal(bones.subject.features.numpy(), decoder.subject.features.numpy())
    assert np.array_equal(bones.subject.joints.numpy(), decoder.subject.joints.numpy())
    with pytest.raises(ValueError, match="parts must be one of"):
        prepare(bare, models, parts="rig")
    with pytest.raises(ValueError, match="needs joints='fit'"):
        prepare(bare, models, joints="field", parts="bones")
    with pytest.raises(ValueError, match="for quadrupeds"):  # no fitted joints to read parts off
        prepare(bare, load_models(category="quadruped"), parts="bones")
    both = prepare(bare, models, weights="heat", parts="bones")  # the heat it already carries, reused
    assert np.array_equal(both.parts, expected) and both.meta["weights"] == "heat"
    auto = prepare(bare, models, parts="auto")  # the decoder's, unless the bones disagree on the arms
    trusted, bones_taken = parts_trusting_bones(decoder_part_probabilities(decoder.subject, models), heat,
                                                models.prior.config.joint_names)
    assert auto.meta["parts"] == ("bones alone" if bones_taken else "decoder")
    assert np.array_equal(auto.parts, trusted) and np.array_equal(auto.subject.parts, trusted)
    assert prepare(bare, models, joints="field", parts="auto").meta["parts"] == "decoder"
    assert prepare(bare, load_models(category="quadruped"), parts="auto").meta["parts"] == "decoder"


def test_parts_trusting_bones_take_the_skeletons_only_where_the_decoder_misread_the_whole_mesh():
    """The decoder's parts stay while they agree with the skeleton's on at least the share ``below`` of
    the vertices, however unsure the decoder is; below it the skeleton's alone are taken, however sure."""
    from zpt_lib.parts import PART_NAMES, parts_trusting_bones

    names = ["LeftArm", "LeftForeArm"]
    upper, lower = PART_NAMES.index("left_upper_arm"), PART_NAMES.index("left_lower_arm")
    heat = np.array([[1.0, 0.0]] * 5 + [[0.0, 1.0]] * 5)  # the bones: five upper arm, five forearm
    decoder = np.full((10, len(PART_NAMES)), 0.01)
    decoder[:, upper] = 0.9  # sure everything is upper arm: agrees on half the vertices
    parts, trusted = parts_trusting_bones(decoder, heat, names, below=0.6, on="mesh")
    assert trusted and list(parts) == [upper] * 5 + [lower] * 5
    parts, trusted = parts_trusting_bones(decoder, heat, names, below=0.5, on="mesh")  # half agree: not below it
    assert not trusted and list(parts) == [upper] * 10
    unsure = np.full((10, len(PART_NAMES)), 0.05)
    unsure[:, lower] = 0.06
    unsure[:8, upper] = 0.07  # barely prefers the upper arm on eight: agrees on 5 + 2 of 10
    parts, trusted = parts_trusting_bones(unsure, heat, names, below=0.6, on="mesh")
    assert not trusted and list(parts) == [upper] * 8 + [lower] * 2


def test_parts_trusting_bones_on_the_arms_read_the_agreement_where_the_bones_put_an_arm():
    """``on="arms"``: a breastplate the bones hand to the legs does not count, only the vertices the
    bones put in an arm do; a mesh with no arm by the bones keeps the decoder's parts."""
    from zpt_lib.parts import PART_NAMES, parts_trusting_bones

    names = ["Spine1", "LeftUpLeg", "LeftArm"]
    chest, leg, arm = (PART_NAMES.index(p) for p in ("chest", "left_upper_leg", "left_upper_arm"))
    heat = np.array([[0.0, 1.0, 0.0]] * 6 + [[1.0, 0.0, 0.0]] * 2 + [[0.0, 0.0, 1.0]] * 2)
    decoder = np.full((10, len(PART_NAMES)), 0.01)
    decoder[:8, chest] = 0.9  # a chest piece the bones give mostly to the leg: agrees on 2 of 10
    decoder[8:, arm] = 0.9  # the arm read alike by both
    assert parts_trusting_bones(decoder, heat, names, below=0.6, on="mesh")[1]
    parts, trusted = parts_trusting_bones(decoder, heat, names, below=0.6, on="arms")
    assert not trusted and list(parts) == [chest] * 8 + [arm] * 2
    decoder[8:, arm], decoder[8:, chest] = 0.01, 0.9  # the arm read as chest: now the bones are taken
    parts, trusted = parts_trusting_bones(decoder, heat, names, below=0.6, on="arms")
    assert trusted and list(parts) == [leg] * 6 + [chest] * 2 + [arm] * 2
    armless = heat[:8]
    assert not parts_trusting_bones(decoder[:8], armless, names, below=0.6, on="arms")[1]
    with pytest.raises(ValueError, match="on must be one of"):
        parts_trusting_bones(decoder, heat, names, on="legs")


def test_parts_with_bones_narrow_the_decoders_by_the_skeletons():
    """Where bone heat puts a vertex on one bone, the decoder's likeliest part among that bone's wins
    even if another part is likelier by the decoder alone; where the decoder is sure, the floor keeps
    its part against the bones."""
    from zpt_lib.parts import PART_NAMES, parts_with_bones

    names = ["LeftArm", "LeftForeArm"]  # upper arm, lower arm
    upper, lower = PART_NAMES.index("left_upper_arm"), PART_NAMES.index("left_lower_arm")
    decoder = np.full((2, len(PART_NAMES)), 0.01)
    decoder[0, [upper, lower]] = 0.6, 0.3  # the decoder leans upper arm, the bones say forearm
    decoder[1, [upper, lower]] = 0.98, 0.001  # the decoder is sure
    heat = np.array([[0.0, 1.0], [0.0, 1.0]])
    assert list(parts_with_bones(decoder, heat, names)) == [lower, upper]


def test_weights_are_carried_from_the_nearest_body_vertices_and_mixed_by_distance():
    body = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5]])
    body_weights = np.eye(5, 3)[[0, 1, 2, 0, 1]].astype(np.float32)
    weights, distance = JF.carried_weights(body[:4] + 1e-9, body, body_weights)  # each on a body vertex
    assert np.allclose(weights, body_weights[:4], atol=1e-5) and np.allclose(distance, 0, atol=1e-6)
    between, _ = JF.carried_weights(np.array([[0.5, 0, 0]]), body, body_weights, neighbours=2)
    assert np.allclose(between, [[0.5, 0.5, 0]])  # halfway: half of each
    share = JF.carried_share(np.array([0.0, 0.08, 1.0]), 1.0, 0.08)
    assert share[0] == 1 and abs(share[1] - np.exp(-1)) < 1e-6 and share[2] < 1e-40
    assert np.array_equal(JF.carried_share(np.array([0.0, 3.0]), 0.25), [0.25, 0.25])


def test_parts_are_carried_by_the_nearest_body_vertices_vote():
    body = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5]])
    body_parts = np.array([3, 1, 1, 0, 2])
    probabilities, parts = JF.carried_parts(body[:4] + 1e-9, body, body_parts, n_parts=4)
    assert probabilities.shape == (4, 4) and np.allclose(probabilities.sum(1), 1)
    assert np.array_equal(parts, body_parts[:4])  # each on a body vertex: that vertex's part
    near_two, near_two_parts = JF.carried_parts(np.array([[0.4, 0.4, 0.0]]), body, body_parts, 4)
    assert near_two_parts[0] == 1 and near_two[0, 1] > 0.5  # two of its nearest say part 1


def test_carried_weights_change_the_pose_only_where_they_are_shared(bodies, models):
    from dataclasses import replace

    from zpt_lib.character import Character
    from zpt_lib.pipeline import prepare
    from zpt_lib.ttt import deform_with

    body = bodies[-1]
    subject = prepare(Character(body.vertices, body.faces, name="held-out body"), models, weights="carried").subject
    codes = np.random.default_rng(0).normal(size=(2, models.prior.config.latent_dim)).astype(np.float32)
    own = deform_with(models.field, replace(subject, carried_weights=None, carried_share=None), codes)
    share, on_the_root = np.zeros(len(body.vertices), np.float32), np.zeros_like(subject.carried_weights)
    share[:10], on_the_root[:, 0] = 1.0, 1.0  # the first ten vertices moved with the hips alone
    mixed = deform_with(models.field, replace(subject, carried_weights=on_the_root, carried_share=share), codes)
    assert np.allclose(mixed[:, 10:], own[:, 10:], atol=1e-6) and not np.allclose(mixed[:, :10], own[:, :10])


def test_the_hold_is_a_spring_near_and_lets_go_far():
    import torch

    d = np.array([0.0, 0.005, 0.05, 1.0, 10.0])
    held = JF.robust_hold(d, 0.05)
    assert held[0] == 0 and abs(held[1] - 0.01 / 1.01) < 1e-12 and held[2] == 0.5
    assert 0.99 < held[3] < held[4] < 1.0
    assert np.allclose(JF.robust_hold(torch.as_tensor(d), 0.05).numpy(), held)


def test_unposing_undoes_a_rest_given_its_rotations_joints_and_weights(bodies):
    from data_gen.rests import rested_body
    from zpt_lib.rest import rest_rotations

    angles = {"arms": 45.0, "elbows": 12.0, "thighs": 6.0, "knees": 8.0}
    rested = rested_body(bodies[-1], angles)
    local = np.asarray(rest_rotations(list(rested.body.joint_names), **angles)).reshape(-1, 3, 3)
    back, joints = JF.unposed(rested.body.vertices, rested.body.joints, local, list(rested.body.joint_parents),
                              rested.body.skin_weights)
    assert back.shape == rested.body.vertices.shape and back.dtype == np.float32
    assert np.abs(joints - rested.t_pose.joints).max() < 1e-5  # each bone carried back, its length kept
    assert np.abs(back - rested.t_pose.vertices).max() < 1e-4  # every vertex back where it was at the T-pose
    assert np.abs(rested.body.vertices - rested.t_pose.vertices).max() > 0.1  # and the rest was far from it
    same, _ = JF.unposed(rested.t_pose.vertices, rested.t_pose.joints, np.broadcast_to(np.eye(3), local.shape),
                         list(rested.body.joint_parents), rested.body.skin_weights)
    assert np.allclose(same, rested.t_pose.vertices, atol=1e-6)  # a T-pose is left as it is


def test_prepare_can_undo_the_rest_on_the_mesh(bodies, models):
    from data_gen.rests import rested_body
    from zpt_lib.character import Character
    from zpt_lib.pipeline import prepare, transfer

    rested = rested_body(bodies[-1], {"arms": 50.0, "elbows": 0.0, "thighs": 0.0, "knees": 0.0})
    bare = Character(rested.body.vertices, rested.body.faces, name="A-posed held-out body")
    relative, undone = prepare(bare, models), prepare(bare, models, rest="unpose")
    assert relative.rest is not None and relative.undone_rest is None and relative.joint_fit is not None
    assert undone.rest is None and undone.undone_rest is not None and undone.meta["rest"] == "unpose"
    assert np.array_equal(undone.character.vertices, bare.vertices)  # the file's mesh is kept as it was
    hands = [list(models.prior.config.joint_names).index(n) for n in ("LeftHand", "RightHand")]
    lifted = undone.subject.joints[0].numpy()[hands, 1] - relative.subject.joints[0].numpy()[hands, 1]
    assert (lifted > 0.1).all()  # the hands carried up from 50 degrees down towards the T-pose
    truth = np.abs(undone.subject.vertices - rested.t_pose.vertices).max(1)
    assert np.median(truth) < 0.02 and truth.max() < np.abs(bare.vertices - rested.t_pose.vertices).max()
    codes = np.zeros((2, models.prior.config.latent_dim), np.float32)
    assert np.array_equal(undone.pose_codes(codes, models.prior), codes)  # poses stay absolute
    posed = transfer(undone, codes, ttt=False)
    assert posed.shape == (2, *bare.vertices.shape)
    assert "undone on the mesh, poses absolute" in undone.rest_in_words(models.prior)
    assert "relative to it" in relative.rest_in_words(models.prior)
    with pytest.raises(ValueError, match="needs joints='fit'"):
        prepare(bare, models, rest="unpose", joints="field")
    with pytest.raises(ValueError, match="are for rest='unpose'"):
        prepare(bare, models, unpose={"rounds": 2})
    with pytest.raises(ValueError, match="unpose settings are"):
        prepare(bare, models, rest="unpose", unpose={"weights": "own"})


def _sheet(x: float, y_range, facing: float, n: int = 6):
    """A square sheet of triangles in the plane x = ``x``, y over ``y_range``, z over [0, 1], its
    normals along +x (``facing`` 1) or -x (-1)."""
    ys, zs = np.meshgrid(np.linspace(*y_range, n), np.linspace(0, 1, n), indexing="ij")
    vertices = np.stack([np.full(ys.size, x), ys.ravel(), zs.ravel()], 1)
    k = np.arange(n * n).reshape(n, n)
    quads = np.stack([k[:-1, :-1].ravel(), k[1:, :-1].ravel(), k[:-1, 1:].ravel(), k[1:, 1:].ravel()], 1)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [2, 1, 3]]])  # (+y, +z): normals +x
    return vertices, faces if facing > 0 else faces[:, ::-1]


def test_inpainted_weights_skip_a_nearer_surface_that_faces_the_other_way():
    """A torso's side (facing +x) with an arm hanging against its lower half: the arm's inner surface
    (facing -x) is the nearest body surface there, so the plain carry hands those torso vertices the
    arm's weights; matched by normals and inpainted, they take the torso's."""
    torso, torso_faces = _sheet(-0.03, (0.0, 1.0), +1)  # the fitted body's torso, a little inside the mesh
    arm, arm_faces = _sheet(0.01, (0.0, 0.5), -1)  # the body's arm, its inner side against the mesh
    body = np.concatenate([torso, arm])
    body_faces = np.concatenate([torso_faces, arm_faces + len(torso)])
    body_weights = np.eye(2, dtype=np.float32)[[0] * len(torso) + [1] * len(arm)]
    mesh, mesh_faces = _sheet(0.0, (0.0, 1.0), +1, n=11)
    plain, _ = JF.carried_weights(mesh, body, body_weights)
    robust, matched = JF.inpainted_weights(mesh, mesh_faces, body, body_faces, body_weights)
    lower = mesh[:, 1] < 0.45
    assert plain[lower, 1].mean() > 0.5  # the plain carry: the arm's
    assert not matched[lower].any() and matched[~lower].any()
    assert np.allclose(robust.sum(1), 1, atol=1e-5) and robust.min() >= 0
    assert np.allclose(robust[:, 0], 1, atol=1e-4)  # every vertex the torso's
    far = mesh + [0.0, 0.0, 5.0]  # a second piece, far from any body: nothing to match, the plain carry kept
    both, _ = JF.inpainted_weights(np.concatenate([mesh, far]), np.concatenate([mesh_faces, mesh_faces + len(mesh)]),
                                   body, body_faces, body_weights)
    assert np.allclose(both[:len(mesh)], robust, atol=1e-5)
    assert np.allclose(both[len(mesh):], JF.carried_weights(far, body, body_weights)[0], atol=1e-5)


def _tube(x0: float, x1: float, radius: float = 0.1, rings: int = 21, sections: int = 12):
    """A closed tube along x from ``x0`` to ``x1`` (its two ends capped): vertices, faces."""
    import trimesh

    tube = trimesh.creation.cylinder(radius=radius, segment=[[x0, 0, 0], [x1, 0, 0]], sections=sections)
    tube = tube.subdivide().subdivide()
    return np.asarray(tube.vertices), np.asarray(tube.faces)


def test_heat_weights_follow_the_nearest_bone_and_blend_smoothly_at_the_joint():
    """An arm as a tube along x with joints at 0, 1 and 2: bone heat gives the first bone's joint
    the near half and the second's the far half, blends them around the elbow, sums to one, and a
    piece of its own (a bracelet held near the far bone) takes the far bone's weights. Copies of a
    vertex at one place (a flat-shaded split) get the same weights."""
    vertices, faces = _tube(0.0, 2.0)
    joints, parents = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]), [-1, 0, 1]
    bracelet, bracelet_faces = _tube(1.6, 1.7, radius=0.2)
    every = np.concatenate([vertices, bracelet, vertices[:3]])  # the last three: split copies of the first
    all_faces = np.concatenate([faces, bracelet_faces + len(vertices), [[len(every) - 3, len(every) - 2, len(every) - 1]]])
    weights = JF.heat_weights(every, all_faces, joints, parents)
    assert weights.shape == (len(every), 3) and weights.min() >= 0 and np.allclose(weights.sum(1), 1, atol=1e-5)
    arm = weights[:len(vertices)]
    x = vertices[:, 0]
    assert arm[(x > 0.1) & (x < 0.6), 0].min() > 0.9 and arm[(x > 1.4) & (x < 1.9), 1].min() > 0.9
    elbow = arm[np.abs(x - 1.0) < 0.05]
    assert 0.2 < elbow[:, 0].mean() < 0.8  # blended across the joint, not a hard cut
    assert weights[len(vertices):len(vertices) + len(bracelet), 1].min() > 0.9
    assert np.array_equal(weights[-3:], weights[:3])


def test_with_the_visibility_test_a_vertex_is_heated_by_the_bone_it_sees():
    """A thick arm (a tube of radius 0.2 about its bone) held just above a thin thigh (radius 0.05,
    its bone 0.3 below the arm's): the arm's underside lies nearer the thigh's bone (0.1) than its own
    (0.2), so plain bone heat gives it the thigh's weights; the segment to the thigh's bone leaves the
    mesh, and with the visibility test the underside takes its own bone's. The thigh is untouched."""
    arm, arm_faces = _tube(0.2, 1.8, radius=0.2)
    thigh, thigh_faces = _tube(0.2, 1.8, radius=0.05)
    thigh = thigh + [0.0, -0.3, 0.0]
    vertices, faces = np.concatenate([arm, thigh]), np.concatenate([arm_faces, thigh_faces + len(arm)])
    joints = np.array([[0.0, 0, 0], [2.0, 0, 0], [0.0, -0.3, 0], [2.0, -0.3, 0]])
    parents = [-1, 0, -1, 2]  # two chains: the arm's joints 0-1, the thigh's 2-3
    underside = (arm[:, 1] < -0.15) & (arm[:, 0] > 0.3) & (arm[:, 0] < 1.7)  # away from the caps
    plain, seen = (JF.heat_weights(vertices, faces, joints, parents, visible=v, pieces_hold_bones=False)
                   for v in (False, True))  # two tubes, but the case is one mesh's: a hand against a thigh
    assert plain[:len(arm)][underside][:, 2:].sum(1).mean() > 0.5  # the thigh's, without the test
    assert seen[:len(arm)][underside][:, :2].sum(1).min() > 0.8  # its own bone's, with it
    assert np.allclose(seen.sum(1), 1, atol=1e-5) and seen.min() >= 0
    assert seen[len(arm):, 2:].sum(1).min() > 0.99 and plain[len(arm):, 2:].sum(1).min() > 0.99
    starts, ends, _ = JF._bones(joints, parents)
    visible = JF.visible_bones(vertices, faces, starts, ends, JF._segment_distances(vertices, starts, ends))
    assert visible[:len(arm)][underside][:, 0].all() and not visible[:len(arm)][underside][:, 2].any()


def _box(lo, hi):
    import trimesh

    box = trimesh.creation.box(bounds=[lo, hi]).subdivide().subdivide()
    return np.asarray(box.vertices), np.asarray(box.faces)


def test_a_piece_that_holds_its_own_bone_is_heated_by_it_alone():
    """A game character's arm built of two boxes (joints at x = 0, 1, 2): the forearm's box reaches
    back past the elbow to x = 0.8, where the upper arm's bone is nearer than its own. Plain bone heat
    gives that end to the upper arm; with ``pieces_hold_bones`` each box holds one bone and takes its
    weights alone (and the bones no piece holds, here the hand's leaf). A hat-like piece holding no
    bone still takes its nearest bone's, and an open piece
    (a sleeve: its inside is not well defined) is heated by every bone, as without the rule."""
    upper, upper_faces = _box([0.0, -0.15, -0.15], [1.05, 0.15, 0.15])
    fore, fore_faces = _box([0.8, -0.1, -0.1], [2.0, 0.1, 0.1])
    cap, cap_faces = _box([1.9, 0.3, -0.1], [2.1, 0.4, 0.1])  # near the far bone, holds none
    vertices = np.concatenate([upper, fore, cap])
    faces = np.concatenate([upper_faces, fore_faces + len(upper), cap_faces + len(upper) + len(fore)])
    joints, parents = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]), [-1, 0, 1]
    plain, held = (JF.heat_weights(vertices, faces, joints, parents, pieces_hold_bones=h) for h in (False, True))
    forearm = slice(len(upper), len(upper) + len(fore))
    near_elbow = fore[:, 0] < 0.9
    assert plain[forearm][near_elbow, 0].mean() > 0.5  # the upper arm's, without the rule
    assert held[forearm][:, 0].max() < 0.01 and held[:len(upper), 0].min() > 0.99
    assert held[forearm][fore[:, 0] < 1.5, 1].min() > 0.99  # its far end shares the hand's leaf bone, held by none
    assert np.allclose(held[-len(cap):], plain[-len(cap):], atol=1e-6) and held[-len(cap):, 1:].sum(1).min() > 0.99
    assert np.allclose(held.sum(1), 1, atol=1e-5) and held.min() >= 0
    opened = np.delete(faces, len(upper_faces), axis=0)  # one face of the forearm's box gone: an open piece
    assert np.allclose(JF.heat_weights(vertices, opened, joints, parents)[forearm][near_elbow, 0],
                       JF.heat_weights(vertices, opened, joints, parents, pieces_hold_bones=False)[forearm][near_elbow, 0])


def test_a_leaf_bone_runs_to_where_it_leaves_the_mesh():
    """A tall head on a neck (a box up the y axis to y = 2, the head joint at y = 0.6 under its
    parent at 0.5): without the mesh the head's bone is half its parent's length (to y = 0.65); with
    it the bone runs up to the box's top, within the probes' spacing, and the top is the head's."""
    vertices, faces = _box([-0.3, 0.0, -0.3], [0.3, 2.0, 0.3])
    joints, parents = np.array([[0.0, 0.1, 0], [0.0, 0.5, 0], [0.0, 0.6, 0]]), [-1, 0, 1]
    _, short, owner = JF._bones(joints, parents)
    _, reaching, _ = JF._bones(joints, parents, (vertices, faces))
    head = np.flatnonzero(owner == 2)[0]
    assert np.isclose(short[head, 1], 0.65)
    spacing = np.linalg.norm(np.ptp(vertices, axis=0)) / 128
    assert 2.0 - spacing - 1e-9 <= reaching[head, 1] <= 2.0
    assert np.allclose(np.delete(reaching, head, 0), np.delete(short, head, 0))
    weights = JF.heat_weights(vertices, faces, joints, parents)
    top = vertices[:, 1] > 1.0
    assert weights[top, 2].min() > 0.9


def test_bone_anchors_hold_the_middle_of_a_bone_and_leave_the_joint_to_the_skinning():
    """A tube along a two-bone chain (joints at x = 0, 1, 2): vertices in the middle of each bone are
    carried by that bone alone, those around the elbow at x = 1 by both, so they are not anchored."""
    vertices, faces = _tube(0.0, 2.0)
    joints = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    anchors = JF.bone_anchors(vertices, faces, joints, [-1, 0, 1])
    heat = JF.heat_weights(vertices, faces, joints, [-1, 0, 1], visible=True)
    assert np.array_equal(JF.bone_anchors(vertices, faces, joints, [-1, 0, 1], weights=heat), anchors)
    x = vertices[:, 0]
    assert (anchors[(x > 0.3) & (x < 0.6)] == 0).all() and (anchors[(x > 1.35) & (x < 1.65)] == 1).all()
    assert (anchors[np.abs(x - 1.0) < 0.03] == -1).all()
    assert set(np.unique(anchors)) <= {-1, 0, 1, 2}
