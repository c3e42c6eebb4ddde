"""Training the pose field from another field's weights (``train_pose(start_from=...)``)."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def tiny(bodies):
    """A tiny field configuration (the shipped prior, a random small shape decoder) and one body's pairs."""
    import torch

    from zpt_lib.config import REPO_ROOT
    from zpt_lib.pose import PoseFieldConfig
    from zpt_lib.prior import load_prior
    from zpt_lib.shape import ShapeConfig, build_model
    from zpt_lib.train import PoseTrainConfig, PoseTrainData

    torch.manual_seed(0)
    prior, _ = load_prior(REPO_ROOT / "checkpoints" / "pose_prior_human.pt")
    shape_model = build_model(ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2))
    config = PoseFieldConfig(prior=prior.config.to_dict(), shape=shape_model.config.to_dict(), hidden=16,
                             weight_layers=1, residual_layers=1, joint_hidden=8)
    codes = np.random.default_rng(0).standard_normal((4, prior.config.latent_dim)).astype(np.float32)
    data = PoseTrainData(["b"], bodies[:1], np.zeros((1, 8), np.float32), codes)
    cfg = PoseTrainConfig(steps=2, pairs_per_step=2, points_per_pair=32, checkpoint_every=10_000)
    return prior, shape_model, config, data, cfg


def test_training_can_start_from_a_saved_field(tiny, tmp_path):
    from dataclasses import replace

    from zpt_lib.train import train_pose

    prior, shape_model, config, data, cfg = tiny
    first = train_pose(data, prior, shape_model, config, cfg, out=tmp_path / "a.pt", progress=False)["field"]
    again = train_pose(data, prior, shape_model, config, replace(cfg, lr=0.0), progress=False,
                       start_from=tmp_path / "a.pt")["field"]
    fresh = train_pose(data, prior, shape_model, config, replace(cfg, lr=0.0), progress=False)["field"]
    mine, same, other = first.state_dict(), again.state_dict(), fresh.state_dict()
    assert all(np.array_equal(mine[k].numpy(), same[k].numpy()) for k in mine)  # lr 0: the start, unchanged
    assert any(not np.array_equal(mine[k].numpy(), other[k].numpy()) for k in mine)


def test_a_field_of_another_configuration_is_refused(tiny, tmp_path):
    from dataclasses import replace

    from zpt_lib.errors import ZptError
    from zpt_lib.train import train_pose

    prior, shape_model, config, data, cfg = tiny
    train_pose(data, prior, shape_model, config, cfg, out=tmp_path / "a.pt", progress=False)
    with pytest.raises(ZptError, match="another configuration"):
        train_pose(data, prior, shape_model, replace(config, hidden=24), cfg, progress=False,
                   start_from=tmp_path / "a.pt")


def test_heads_can_start_from_a_field_on_another_shape_decoder(tiny, tmp_path):
    from dataclasses import replace

    import torch

    from zpt_lib.errors import ZptError
    from zpt_lib.train import train_pose

    prior, shape_model, config, data, cfg = tiny
    first = train_pose(data, prior, shape_model, config, cfg, out=tmp_path / "a.pt", progress=False)["field"]
    tuned = type(shape_model)(shape_model.config)  # the same configuration, other weights (a fine-tuned decoder)
    tuned.load_state_dict({k: v + 0.01 for k, v in shape_model.state_dict().items()})
    with pytest.raises(ZptError, match="not the one given"):
        train_pose(data, prior, tuned, config, cfg, progress=False, start_from=tmp_path / "a.pt")
    again = train_pose(data, prior, tuned, config, replace(cfg, lr=0.0), progress=False, start_from=tmp_path / "a.pt",
                       start_other_shape=True)["field"]
    mine, theirs = first.state_dict(), again.state_dict()
    assert all(torch.equal(mine[k], theirs[k]) for k in mine if not k.startswith("shape."))  # the heads start
    assert all(torch.equal(theirs[f"shape.{k}"], v) for k, v in tuned.state_dict().items())  # the given decoder inside
