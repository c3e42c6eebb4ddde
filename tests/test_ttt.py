"""Test-time training: it lowers its own objective, batched equals one-by-one, terms switch off."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from zpt_lib import ttt as T


@pytest.fixture
def setup(tiny_ttt):
    return tiny_ttt


def test_ttt_lowers_its_objective(setup):
    field, body, character, codes = setup
    params, history = T.fine_tune(field, character, body, codes[:1], T.TTTConfig(steps=15))
    assert len(history) == 16
    assert history[-1]["objective"][0] < history[0]["objective"][0]
    before = T.deform_with(field, character, codes[:1])
    after = T.deform_with(field, character, codes[:1], params)
    assert before.shape == after.shape == (1, len(character.vertices), 3)
    assert not np.allclose(before, after)
    # the field itself is untouched: TTT tuned copies
    assert np.allclose(T.deform_with(field, character, codes[:1]), before)


@pytest.mark.parametrize("heads,layers", [(("R",), None), (("W", "R"), None), (("W", "R"), 1)])
def test_batched_and_one_by_one_agree(setup, heads, layers):
    field, body, character, codes = setup
    cfg = T.TTTConfig(steps=5, heads=heads, layers=layers)
    batched, _ = T.fine_tune(field, character, body, codes, cfg)
    posed = T.deform_with(field, character, codes, batched)
    for i in range(len(codes)):
        single, _ = T.fine_tune(field, character, body, codes[i:i + 1], cfg)
        for k in batched:
            assert torch.allclose(batched[k][i], single[k][0], atol=1e-5), k
        assert np.allclose(posed[i], T.deform_with(field, character, codes[i:i + 1], single)[0], atol=1e-5)


def test_terms_switch_off(setup):
    field, body, character, codes = setup
    cfg = T.TTTConfig(steps=3, w_volume=0.0, w_edge=0.0)
    _, history = T.fine_tune(field, character, body, codes[:1], cfg)
    h = history[0]
    assert np.allclose(h["objective"], cfg.w_driving * h["driving"])
    untouched, _ = T.fine_tune(field, character, body, codes[:1], replace(cfg, w_driving=0.0))
    start = T.head_copies(field, 1, cfg.heads, cfg.layers)
    assert all(torch.equal(untouched[k], start[k].detach()) for k in start)  # nothing to minimise, nothing moves


def test_the_driving_body_can_be_skinned_about_its_own_rig_joints(setup):
    field, body, character, codes = setup
    rig = T.TTTConfig(steps=2)  # the default: the rig's joints
    predicted = T.TTTConfig(steps=2, driving_joints="predicted")
    driving = lambda b, cfg: np.stack([h["driving"] for h in T.fine_tune(field, character, b, codes[:1], cfg)[1]])
    by_rig = driving(body, rig)
    elsewhere = replace(body, joints=body.joints + 0.05)  # M's joints found elsewhere on the body
    assert np.allclose(driving(elsewhere, rig), by_rig)  # the rig's joints are used, not M's
    assert not np.allclose(driving(elsewhere, predicted), by_rig)
    at_rig = replace(body, joints=torch.as_tensor(body.rig_joints, dtype=torch.float32)[None])
    assert np.allclose(driving(at_rig, predicted), by_rig, atol=1e-6)
    with pytest.raises(ValueError, match="driving_joints"):
        T.fine_tune(field, character, body, codes[:1], T.TTTConfig(steps=1, driving_joints="mean"))


def test_the_edge_slack_leaves_small_changes_unpenalised(setup):
    field, body, character, codes = setup
    edge = lambda slack: float(T.ttt_losses(field, T.tuning_pair(field, character, body, codes[:1],  # noqa: E731
                                                                 T.TTTConfig(edge_slack=slack)), None)["edge"][0])
    assert edge(1e9) == 0.0 < edge(0.05) < edge(0.0)  # M alone stretches some edges by more than 5%, not all


def test_each_category_has_its_defaults():
    assert T.TTTConfig.for_category("human") == T.TTTConfig()
    animals = T.TTTConfig.for_category("quadruped", steps=2)
    assert animals.steps == 2 and animals.w_driving == T.CATEGORY_TTT["quadruped"]["w_driving"] != T.TTTConfig().w_driving
    with pytest.raises(ValueError, match="bird"):
        T.TTTConfig.for_category("bird")


def test_only_the_last_layers_are_tuned(setup):
    field, body, character, codes = setup
    cfg = T.TTTConfig(steps=5, layers=1)
    params, history = T.fine_tune(field, character, body, codes[:1], cfg)
    last = {name: len(getattr(field, name)) - 1 for name in ("W", "R")}
    assert sorted(params) == sorted(f"{n}.{i}.{p}" for n, i in last.items() for p in ("weight", "bias"))
    assert history[-1]["objective"][0] < history[0]["objective"][0]
    # the frozen layers run once up front; the result is the same as running the whole head per step
    full = {k: v for k, v in T.head_copies(field, 1).items()}
    full.update(params)
    assert np.allclose(T.deform_with(field, character, codes[:1], params),
                       T.deform_with(field, character, codes[:1], full), atol=1e-6)


def test_one_shared_copy_for_a_clip(setup):
    """shared=True tunes one copy of the heads on the sum of the poses' objectives: it lowers that
    sum, and posing with the one copy is posing with it repeated for every pose."""
    field, body, character, codes = setup
    params, history = T.fine_tune(field, character, body, codes, T.TTTConfig(steps=10), shared=True)
    assert all(v.shape[0] == 1 for v in params.values())
    assert history[-1]["objective"].sum() < history[0]["objective"].sum()
    repeated = {k: v.repeat(len(codes), *([1] * (v.dim() - 1))) for k, v in params.items()}
    assert np.allclose(T.deform_with(field, character, codes, params),
                       T.deform_with(field, character, codes, repeated), atol=1e-5)
    per_pose, _ = T.fine_tune(field, character, body, codes, T.TTTConfig(steps=10))
    assert not np.allclose(T.deform_with(field, character, codes, params),
                           T.deform_with(field, character, codes, per_pose), atol=1e-5)


def test_an_overshooting_run_keeps_its_best_step(setup):
    """With a step size far too large the objective rises again; each copy returned is the one of
    its lowest objective, the same weights a run stopped at that step ends with."""
    field, body, character, codes = setup
    cfg = T.TTTConfig(steps=8, lr=0.3)
    params, history = T.fine_tune(field, character, body, codes[:1], cfg)
    objectives = [h["objective"][0] for h in history]
    best = int(np.argmin(objectives))
    assert best < cfg.steps, "the test needs a run that overshoots"
    shorter, _ = T.fine_tune(field, character, body, codes[:1], replace(cfg, steps=best))
    for k in params:
        assert torch.allclose(params[k], shorter[k], atol=1e-6), k


def test_volume_pairs_are_drawn_as_a_loop_over_labels_would_draw_them():
    """The vectorised draw of one member per chosen part takes the same random numbers in the same
    order as ``rng.choice`` of each part's members, one after another: the same pairs, so the
    same tuning, only without 6,000 Python calls."""
    rng = np.random.default_rng(3)
    for seed in range(5):
        parts = rng.integers(0, 9, int(rng.integers(30, 3000)))
        chosen = rng.choice(np.unique(parts), 500)
        looped = np.random.default_rng(seed)
        expected = [looped.choice(np.flatnonzero(parts == c)) for c in chosen]
        drawn = T._member_of(parts, chosen, np.random.default_rng(seed))
        assert drawn.tolist() == expected and (parts[drawn] == chosen).all()


def test_faces_drawn_as_rings_are_whole_one_rings_that_share_their_corners(sphere):
    """Rings: as many distinct usable faces as asked, each vertex's whole ring before the next
    vertex's (all but the last ring complete), on fewer corners than faces drawn one by one."""
    _, faces = sphere
    usable = np.arange(len(faces))[::2]  # a mesh where every other face is unusable
    drawn = T._face_rings(faces, usable, 300, np.random.default_rng(0))
    assert len(drawn) == len(set(drawn.tolist())) == 300 and np.isin(drawn, usable).all()
    one_by_one = np.random.default_rng(0).choice(usable, 300, replace=False)
    assert len(np.unique(faces[drawn])) < 0.75 * len(np.unique(faces[one_by_one]))
    around = lambda v: set(usable[(faces[usable] == v).any(1)].tolist())  # noqa: E731
    counts = np.bincount(faces[drawn].ravel(), minlength=faces.max() + 1)
    complete = [v for v in np.flatnonzero(counts) if around(v) <= set(drawn.tolist())]
    assert len(complete) >= 300 / 6 * 0.5  # rings of about 6 faces, overlapping: many whole ones
    assert (T._face_rings(faces, usable, 300, np.random.default_rng(0)) == drawn).all()


def test_key_poses_go_where_the_clip_moves():
    """Sixty frames standing still and a kick of eight different frames: after the first key (the
    frame nearest the mean, a standing one) every key lands in the kick, none is repeated, and a clip
    of one repeated pose gives one key."""
    rng = np.random.default_rng(0)
    standing, kick = np.zeros((60, 32)), 1.0 + rng.normal(0, 1.0, (8, 32))
    clip = np.concatenate([standing[:30], kick, standing[30:]])
    keys = T.key_poses(clip, 5)
    assert len(set(keys.tolist())) == 5 and 30 <= keys[1:].min() and keys[1:].max() < 38
    assert np.all(clip[keys[0]] == 0)
    assert (T.key_poses(clip, 5) == keys).all()
    assert T.key_poses(standing, 5).tolist() == [0]


def test_key_pose_weights_are_a_smooth_blend_that_favours_the_nearest_key():
    rng = np.random.default_rng(1)
    keys = rng.normal(0, 1, (4, 32))
    path = keys[0] + np.linspace(0, 1, 50)[:, None] * (keys[1] - keys[0])  # from key 0 to key 1
    weights = T.key_pose_weights(path, keys)
    assert np.allclose(weights.sum(1), 1) and (weights >= 0).all()
    assert weights[0].argmax() == 0 and weights[-1].argmax() == 1
    assert np.abs(np.diff(weights, axis=0)).max() < 0.2  # no jump from one frame to the next
    nearest = T.key_pose_weights(path, keys, softness=0)
    assert set(np.unique(nearest)) == {0.0, 1.0} and (nearest.argmax(1) == weights.argmax(1)).all()


def test_a_clip_tuned_once_poses_its_key_frames_as_the_per_frame_path_does(setup):
    """``transfer_clip(..., ttt_once=True)``: a key frame gets its own tuning (the per-frame path's,
    so the same pose), and with ``ttt_softness=0`` every other frame takes its nearest key's heads."""
    from types import SimpleNamespace

    from zpt_lib.pipeline import Models, Prepared, transfer_clip

    field, body, character, codes = setup
    clip = np.concatenate([codes[:1] + 0.01 * np.arange(3)[:, None], codes[1:2] + 0.01 * np.arange(3)[:, None]]).astype(np.float32)
    models = Models(None, None, field.prior, field, body, None, "human")
    prepared = Prepared(SimpleNamespace(name="character"), character.code, character.parts, character, 0.0)
    cfg = T.TTTConfig(steps=3)
    once = transfer_clip(prepared, clip, models=models, ttt_config=cfg, progress=False, frame="normalised",
                         ttt_once=True, ttt_keys=2, ttt_softness=0)
    per_frame = transfer_clip(prepared, clip, models=models, ttt_config=cfg, progress=False, frame="normalised")
    keys = T.key_poses(clip, 2)
    assert np.allclose(once[keys], per_frame[keys], atol=1e-5)
    tuned, _ = T.fine_tune(field, character, body, clip[keys], cfg)
    nearest = np.linalg.norm(clip[:, None] - clip[keys][None], axis=-1).argmin(1)
    for frame in range(len(clip)):
        own = {k: v[nearest[frame]:nearest[frame] + 1] for k, v in tuned.items()}
        assert np.allclose(once[frame], T.deform_with(field, character, clip[frame], own)[0], atol=1e-5)


def test_the_mixed_share_is_tuned_only_when_asked_and_moves_every_vertex_by_one_shift(setup):
    """``share_lr`` > 0 (the default) on a subject with mixed-in weights: each pose's copy holds one
    shift of the share, which TTT moves and the posing applies (clipped to [0, 1]); ``share_lr`` 0 or no
    mixed-in weights: no shift among the tuned parameters, the posing as before."""
    field, body, character, codes = setup
    n_joints = field.prior.n_joints
    on_the_root = np.eye(n_joints, dtype=np.float32)[np.zeros(len(character.vertices), int)]
    mixed = replace(character, carried_weights=on_the_root,
                    carried_share=np.full(len(character.vertices), 0.25, np.float32))
    cfg = T.TTTConfig(steps=4, share_lr=0.0)
    plain, _ = T.fine_tune(field, mixed, body, codes[:2], cfg)
    assert T.SHARE_SHIFT not in plain
    assert T.SHARE_SHIFT not in T.fine_tune(field, character, body, codes[:1], replace(cfg, share_lr=0.1))[0]
    tuned, _ = T.fine_tune(field, mixed, body, codes[:2], replace(cfg, share_lr=0.1))
    shift = tuned[T.SHARE_SHIFT]
    assert shift.shape == (2, 1) and shift.abs().min() > 0 and shift.abs().max() <= 4 * 0.1 * 1.01  # Adam: about one step size a step
    # posing with the tuned copies is posing with their heads and the shifted share, by hand
    heads = {k: v for k, v in tuned.items() if k != T.SHARE_SHIFT}
    for i in range(2):
        moved = replace(mixed, carried_share=np.clip(mixed.carried_share + float(shift[i, 0]), 0, 1))
        by_hand = T.deform_with(field, moved, codes[i:i + 1], {k: v[i:i + 1] for k, v in heads.items()})
        assert np.allclose(T.deform_with(field, mixed, codes[i:i + 1], {k: v[i:i + 1] for k, v in tuned.items()}),
                           by_hand, atol=1e-5)
    weights, mix = torch.full((1, 3, 2), 0.5), (torch.tensor([[1.0, 0.0]] * 3), torch.full((3, 1), 0.9))
    assert torch.allclose(T.with_carried(weights, mix, {T.SHARE_SHIFT: torch.tensor([[0.5]])})[0, :, 0],
                          torch.ones(3))  # 0.9 + 0.5 clipped to a full share


def test_the_bone_term_pulls_anchored_points_to_their_bones_motion(setup):
    """With bone anchors and ``w_bones`` > 0, TTT scores a fourth term (where the anchored sampled
    points are against their bones' rigid motion) and lowers it; at weight 0 the tuning is today's,
    bitwise; a weight without anchors is an error, not a silent no-op."""
    field, body, character, codes = setup
    anchors = np.full(len(character.vertices), -1)
    anchors[::3] = 0  # every third vertex held to the root's motion
    anchored = replace(character, bone_anchors=anchors)
    cfg = T.TTTConfig(steps=4)
    today, _ = T.fine_tune(field, character, body, codes[:2], cfg)
    same, _ = T.fine_tune(field, anchored, body, codes[:2], replace(cfg, w_bones=0.0))
    assert all(torch.equal(same[k], today[k]) for k in today)
    with pytest.raises(ValueError, match="bone anchors"):
        T.fine_tune(field, character, body, codes[:2], replace(cfg, w_bones=1.0))
    pair = T.tuning_pair(field, anchored, body, codes[:2], cfg)
    assert pair.anchored is not None and (anchors[pair.samples.points[pair.anchored]] == 0).all()
    _, history = T.fine_tune(field, anchored, body, codes[:2], replace(cfg, w_bones=1000.0))  # the term dominates
    bones = np.stack([h["bones"] for h in history])
    assert (bones[1:].min(0) < 0.99 * bones[0]).all()
    # the targets are the root's rigid motion of the anchored points, as LBS with all weight on it
    from zpt_lib.skeleton import lbs

    rotations = field.prior.decode(torch.as_tensor(codes[:2]))
    points = character.vertices[pair.samples.points[pair.anchored]]
    on_the_root = np.eye(field.prior.n_joints, dtype=np.float32)[np.zeros(len(points), int)]
    expected, _ = lbs(torch.as_tensor(points), torch.as_tensor(on_the_root), rotations, character.joints[0], field.parents)
    assert torch.allclose(pair.anchor_targets, expected, atol=1e-5)
