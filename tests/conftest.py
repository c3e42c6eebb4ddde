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
