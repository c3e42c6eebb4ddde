"""The shared training loop: schedule, logging, resuming; the networks are plain module-level classes."""

import ast
import copy
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch

from zpt_lib.config import REPO_ROOT
from zpt_lib.training import cosine_lr_share, new_record, train_loop


class _Config:
    steps, lr, final_lr_share, log_every, checkpoint_every = 20, 0.05, 0.1, 3, 5


class _Broken(Exception):
    pass


def _setup(seed=0):
    torch.manual_seed(seed)
    model = torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.SiLU(), torch.nn.Linear(8, 1))
    return model, torch.optim.Adam(model.parameters(), lr=_Config.lr), np.random.default_rng(seed)


def _loss_at(model, state):
    def loss_at(step):
        x = torch.as_tensor(state["rng"].normal(size=(16, 3)), dtype=torch.float32)
        loss = ((model(x)[:, 0] - x.sum(1)) ** 2).mean()
        return {"fit": loss, "total": loss}
    return loss_at


def test_the_learning_rate_follows_a_cosine_down_to_its_final_share():
    shares = [cosine_lr_share(_Config, s) for s in range(_Config.steps + 1)]
    assert shares[0] == pytest.approx(1.0) and shares[-1] == pytest.approx(_Config.final_lr_share)
    assert np.all(np.diff(shares) < 0)


def test_the_loop_logs_every_few_steps_and_the_last():
    model, opt, rng = _setup()
    record = train_loop(opt, _Config, _loss_at(model, {"rng": rng}), new_record(), "test", progress=False)
    assert record["steps"] == [0, 3, 6, 9, 12, 15, 18, 19]
    assert record["losses"][-1]["total"] < record["losses"][0]["total"]
    assert opt.param_groups[0]["lr"] == pytest.approx(_Config.lr * cosine_lr_share(_Config, _Config.steps - 1))
    assert record["seconds"] > 0


def test_a_run_broken_after_a_checkpoint_and_resumed_ends_as_an_unbroken_one():
    straight, opt, rng = _setup()
    unbroken = train_loop(opt, _Config, _loss_at(straight, {"rng": rng}), new_record(), "test", progress=False)

    model, opt, rng = _setup()
    state = {"rng": rng}
    saved = {}

    def checkpoint(step):
        saved.update(model=copy.deepcopy(model.state_dict()), opt=copy.deepcopy(opt.state_dict()),
                     record=copy.deepcopy(record), rng=copy.deepcopy(state["rng"]))

    def break_at_12(step, seconds):
        if step == 12:
            raise _Broken

    record = new_record()
    with pytest.raises(_Broken):
        train_loop(opt, _Config, _loss_at(model, state), record, "test", False, checkpoint, break_at_12)
    assert saved["record"]["steps"][-1] == 9  # the last checkpoint: after step 9

    model, opt, _ = _setup(seed=1)  # other weights: everything must come from the checkpoint
    model.load_state_dict(saved["model"])
    opt.load_state_dict(saved["opt"])
    state["rng"] = saved["rng"]
    resumed = train_loop(opt, _Config, _loss_at(model, state), saved["record"], "test", False, checkpoint)
    assert resumed["steps"] == unbroken["steps"] and resumed["losses"] == unbroken["losses"]
    for k, v in straight.state_dict().items():
        assert torch.equal(v, model.state_dict()[k]), k


def test_the_networks_are_module_level_classes_that_pickle():
    from zpt_lib.pose import PoseFieldConfig, build_pose_field
    from zpt_lib.prior import load_prior
    from zpt_lib.shape import ShapeConfig, build_model

    prior, _ = load_prior(REPO_ROOT / "checkpoints" / "pose_prior_human.pt")
    shape = build_model(ShapeConfig(code_dim=8, hidden=16, embed_dim=8, layers=2, n_frequencies=2))
    field = build_pose_field(PoseFieldConfig(prior=prior.config.to_dict(), shape=shape.config.to_dict(), hidden=16,
                                             weight_layers=1, residual_layers=1, joint_hidden=8), prior, shape)
    for net in (prior, shape, field):
        assert type(net).__module__ == "zpt_lib.nets" and "<locals>" not in type(net).__qualname__
        again = pickle.loads(pickle.dumps(net))
        assert all(torch.equal(v, again.state_dict()[k]) for k, v in net.state_dict().items())


def _imports_at_top(path: Path) -> set:
    """The zpt_lib modules a module imports when it is imported (not inside its functions)."""
    tree = ast.parse(path.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("zpt_lib"):
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.startswith("zpt_lib"))
    return names


def _imports_anywhere(path: Path) -> set:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("zpt_lib"):
            names.add(node.module)
    return names


def test_no_import_cycle_between_the_models_and_their_training():
    """``prior`` once took its schedule from ``train`` while ``train`` imported ``prior``: the
    shared loop lives in ``training``, which imports no model module."""
    lib = REPO_ROOT / "zpt_lib"
    assert _imports_anywhere(lib / "training.py") == set()
    assert "zpt_lib.train" not in _imports_anywhere(lib / "prior.py")
    for model in ("shape", "prior", "pose"):  # numpy-first: torch and the nets only inside functions
        assert "zpt_lib.nets" not in _imports_at_top(lib / f"{model}.py")
        assert "import torch" not in [ast.unparse(n) for n in ast.parse((lib / f"{model}.py").read_text()).body]
