import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def realdata():
    """The vendored developer set (examples/realdata): part of the repository, so never skipped."""
    from zpt_lib.config import REALDATA

    assert REALDATA.is_dir(), f"{REALDATA} is missing: it is part of the repository"
    return REALDATA


@pytest.fixture(scope="session")
def bodies():
    """Three Anny bodies (train seeds) and one held-out (validation) body, built once per session."""
    from data_gen.bodies import make_body, sample_body_params
    from data_gen.build import TRAIN_BODY_SEED, VALIDATION_BODY_SEED

    seeds = [TRAIN_BODY_SEED, TRAIN_BODY_SEED + 1, TRAIN_BODY_SEED + 2, VALIDATION_BODY_SEED]
    return [make_body(sample_body_params(s), name=f"b{s}") for s in seeds]


@pytest.fixture
def sphere():
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=4, radius=0.5)
    return np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int64)


@pytest.fixture(scope="module")
def tiny_ttt(bodies):
    """A small pose field (the shipped prior inside, a random shape decoder) with a residual head that
    does something, as after training; a driving body and a character as TTT subjects; three pose
    codes. ``(field, body, character, codes)``."""
    import torch

    from zpt_lib import ttt as T
    from zpt_lib.config import REPO_ROOT
    from zpt_lib.pose import PoseFieldConfig, build_pose_field
    from zpt_lib.prior import load_prior
    from zpt_lib.shape import ShapeConfig, build_model

    torch.manual_seed(0)
    prior, _ = load_prior(REPO_ROOT / "checkpoints" / "pose_prior_human.pt")
    shape_model = build_model(ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2))
    config = PoseFieldConfig(prior=prior.config.to_dict(), shape=shape_model.config.to_dict(), hidden=32,
                             weight_layers=2, residual_layers=2, joint_hidden=16)
    field = build_pose_field(config, prior, shape_model)
    with torch.no_grad():
        field.R[-1].weight.normal_(0, 0.05)
    rng = np.random.default_rng(0)
    b, c = bodies[0], bodies[3]
    body = T.make_subject(field, b.vertices, b.faces, rng.normal(0, 0.1, 8), parts=b.parts,
                          skin_weights=b.skin_weights, rig_joints=b.joints, rig_parents=b.joint_parents)
    character = T.make_subject(field, c.vertices, c.faces, rng.normal(0, 0.1, 8), parts=c.parts)
    codes = rng.normal(0, 0.7, (3, 32)).astype(np.float32)
    return field, body, character, codes
