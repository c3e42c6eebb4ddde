"""Bodies at a drawn rest (data_gen.rests) and the pose field's pairs made from them."""

import numpy as np
import pytest


def _upper_arm_degrees_below_horizontal(body, side: str) -> float:
    names = list(body.joint_names)
    arm, forearm = names.index(f"{side}Arm"), names.index(f"{side}ForeArm")
    v = body.joints[forearm] - body.joints[arm]
    return float(np.degrees(np.arctan2(-v[1], abs(v[0]))))


def test_a_drawn_rest_is_the_body_posed_by_its_own_rig_and_normalised(bodies):
    from data_gen.rests import REST_RANGES, draw_rest, rested_body
    from zpt_lib.rest import rest_rotations
    from zpt_lib.skeleton import pose_character

    angles = draw_rest(np.random.default_rng(3))
    assert all(low <= angles[k] <= high for k, (low, high) in REST_RANGES.items())
    rested = rested_body(bodies[0], angles, "copy")
    v = rested.body.vertices
    assert v[:, 1].min() == pytest.approx(0.0, abs=1e-6) and np.ptp(v[:, 1]) == pytest.approx(1.0, abs=1e-5)
    for side in ("Left", "Right"):  # the arms hang as drawn; at the T-pose they are level
        assert _upper_arm_degrees_below_horizontal(rested.body, side) == pytest.approx(angles["arms"], abs=0.5)
        assert abs(_upper_arm_degrees_below_horizontal(rested.t_pose, side)) < 2.0
    # the T-pose in the rest's frame, posed by the rest's rotations, is the rest
    again = pose_character(rested.t_pose, rest_rotations(list(bodies[0].joint_names), **angles))
    assert np.abs(again - v).max() < 1e-5
    assert np.array_equal(rested.body.skin_weights, bodies[0].skin_weights)
    with pytest.raises(ValueError, match="needs a rig"):
        from zpt_lib.character import Character

        rested_body(Character(bodies[0].vertices, bodies[0].faces, name="bare"), angles)


def _on_surface(points, vertices, faces) -> float:
    """Largest distance of ``points`` from the mesh."""
    import igl

    d, _, _ = igl.point_mesh_squared_distance(points.astype(np.float64), vertices.astype(np.float64),
                                              faces.astype(np.int64))
    return float(np.sqrt(d.max()))


def test_a_drawn_rest_pair_starts_at_the_rest_and_ends_at_the_absolute_pose(bodies):
    """The field sees the body at its drawn rest; the target is the body posed from its T-pose (the
    pose stays absolute), not the rest posed further; the joints it learns are the rest's."""
    import torch

    from data_gen.rests import draw_rest, rested_body
    from zpt_lib.config import REPO_ROOT
    from zpt_lib.prior import load_prior
    from zpt_lib.skeleton import pose_character
    from zpt_lib.train import PairSampler, PoseTrainConfig, PoseTrainData

    prior, _ = load_prior(REPO_ROOT / "checkpoints" / "pose_prior_human.pt")
    body = bodies[0]
    rested = rested_body(body, {**draw_rest(np.random.default_rng(0)), "arms": 50.0}, "copy")
    code = np.random.default_rng(1).standard_normal((1, prior.config.latent_dim)).astype(np.float32)
    data = PoseTrainData(["b", "b#rest0"], [body, rested.t_pose], np.zeros((2, 8), np.float32), code,
                         rests=[body, rested.body])
    cfg = PoseTrainConfig(pairs_per_step=6, points_per_pair=64, prior_sample_share=0.0, code_noise=0.0)
    batch = PairSampler(data, prior, cfg, np.random.default_rng(2)).sample()
    with torch.no_grad():
        rotations = prior.decode(torch.as_tensor(code))[0].double().numpy()
    seen = set()
    for row in range(cfg.pairs_per_step):
        which = 1 if np.allclose(batch["joints"][row].numpy(), rested.body.joints, atol=1e-6) else 0
        seen.add(which)
        at_rest = data.rests[which]
        x, target = batch["x"][row].numpy(), (batch["x"][row] + batch["offsets"][row]).numpy()
        assert _on_surface(x, at_rest.vertices, at_rest.faces) < 1e-5
        posed = pose_character(data.bodies[which], rotations)
        assert _on_surface(target, posed, body.faces) < 1e-4
        if which == 1:  # posing the rest itself by the pose would land elsewhere
            assert _on_surface(target, pose_character(rested.body, rotations), body.faces) > 1e-2
    assert seen == {0, 1}
