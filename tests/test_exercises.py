"""The core-method exercises' checks: a right answer passes, the usual wrong answers are told why."""

import numpy as np
import pytest
import torch
import torch.nn.functional as Fn

from zpt_lib import exercises as E
from zpt_lib import ttt as T
from zpt_lib.config import REPO_ROOT


def _said(capsys) -> str:
    return capsys.readouterr().out


def _fit(model, points, inside, start, steps=60, lr=3e-2):
    x = torch.as_tensor(points, dtype=torch.float32)[None]
    y = torch.as_tensor(inside, dtype=torch.float32)[None]
    code = torch.tensor(np.asarray(start), dtype=torch.float32)[None].requires_grad_(True)
    opt = torch.optim.Adam([code], lr=lr)
    for _ in range(steps):
        loss = Fn.binary_cross_entropy_with_logits(model(x, code)["occupancy"], y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return code.detach()[0]


@pytest.fixture(scope="module")
def shape_case(bodies):
    from zpt_lib import shape as S
    from zpt_lib.geometry import sample_occupancy

    model, codes, _ = S.load_shape(REPO_ROOT / "checkpoints" / "shape_human.pt")
    body = bodies[3]  # a validation body: not a training code
    points, inside = sample_occupancy(body.vertices, body.faces, 3000, np.random.default_rng(0))
    held = sample_occupancy(body.vertices, body.faces, 2000, np.random.default_rng(1))
    library, _ = S.fit_code(model, points, inside, S.FitSchedule(n_points=3000), init=codes)
    return model, points, inside, held, library.numpy(), codes.mean(0).numpy()


def test_the_fit_loop_check(shape_case, capsys):
    model, points, inside, held, library, start = shape_case
    E.check_fit_loop(_fit, model, points, inside, start, held, library)
    assert _said(capsys).startswith("Correct!")
    E.check_fit_loop(lambda m, p, i, s: s, model, points, inside, start, held, library)  # no fit at all
    assert "should lower it" in _said(capsys)

    def fits_the_decoder_too(m, p, i, s):
        opt = torch.optim.SGD(m.parameters(), lr=1e-3)
        loss = Fn.binary_cross_entropy_with_logits(m(torch.as_tensor(p[None], dtype=torch.float32),
                                                     torch.as_tensor(s)[None])["occupancy"], torch.as_tensor(i[None]).float())
        loss.backward()
        opt.step()
        return _fit(m, p, i, s)

    state = {k: v.clone() for k, v in model.state_dict().items()}
    E.check_fit_loop(fits_the_decoder_too, model, points, inside, start, held, library)
    assert "the decoder changed" in _said(capsys)
    model.load_state_dict(state)


def test_the_part_loss_check(capsys):
    E.check_part_loss(lambda logits, parts: Fn.cross_entropy(logits, parts, ignore_index=-1))
    assert _said(capsys).startswith("Correct!")
    E.check_part_loss(lambda logits, parts: Fn.cross_entropy(logits, parts.clamp(min=0)))  # -1 read as part 0
    assert _said(capsys).startswith("Not yet")
    E.check_part_loss(lambda logits, parts: Fn.cross_entropy(logits, parts, ignore_index=-1, reduction="sum"))
    assert _said(capsys).startswith("Not yet")


def test_the_volume_and_driving_loss_checks(capsys):
    def volume(rest, posed, i, j):
        return np.mean((np.linalg.norm(rest[i] - rest[j], axis=1) - np.linalg.norm(posed[i] - posed[j], axis=1)) ** 2)

    E.check_volume_loss(volume)
    assert _said(capsys).startswith("Correct!")
    E.check_volume_loss(lambda rest, posed, i, j: np.mean((posed - rest) ** 2))  # positions, not distances
    assert "rigid motion" in _said(capsys)
    E.check_driving_loss(lambda pred, target: ((pred - target) ** 2).sum(-1).mean())
    assert _said(capsys).startswith("Correct!")
    E.check_driving_loss(lambda pred, target: ((pred - target) ** 2).mean())
    assert "sum over x, y, z" in _said(capsys)
    E.check_driving_loss(lambda pred, target: np.abs(pred - target).sum(-1).mean())
    assert "quadruple" in _said(capsys)


@pytest.fixture
def ttt_case(tiny_ttt):
    field, body, character, codes = tiny_ttt
    return field, character, body, codes[:2]


def _tune(field, character, body, codes, cfg, steps=None):
    pair = T.tuning_pair(field, character, body, codes, cfg)
    params = T.head_copies(field, len(codes), cfg.heads, cfg.layers)
    opt = torch.optim.Adam(params.values(), lr=cfg.lr)
    for _ in range(cfg.steps if steps is None else steps):
        loss = T.objective(T.ttt_losses(field, pair, params), cfg).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return params


def test_the_ttt_loop_check(ttt_case, capsys):
    field, character, body, codes = ttt_case
    E.check_ttt_loop(_tune, field, character, body, codes)
    assert _said(capsys).startswith("Correct!")
    E.check_ttt_loop(lambda f, c, b, m, cfg: T.head_copies(f, len(m), cfg.heads, cfg.layers), field, character, body,
                     codes)  # returns the trained heads untouched
    assert "it should fall" in _said(capsys)
    E.check_ttt_loop(lambda f, c, b, m, cfg: _tune(f, c, b, m, cfg, steps=1), field, character, body, codes)
    assert "get further" in _said(capsys)


def test_the_per_part_accuracy_check(capsys):
    def per_part(predicted, truth, n_parts):
        return np.array([np.mean(predicted[truth == k] == k) if (truth == k).any() else np.nan for k in range(n_parts)])

    E.check_per_part_accuracy(per_part)
    assert _said(capsys).startswith("Correct!")
    E.check_per_part_accuracy(lambda p, t, n: np.array([np.mean(p[t == k] == k) if (t == k).any() else 0.0
                                                         for k in range(n)]))
    assert "NaN" in _said(capsys)
    E.check_per_part_accuracy(lambda p, t, n: np.array([np.sum(p[t == k] == k) / len(t) if (t == k).any() else np.nan
                                                         for k in range(n)]))
    assert _said(capsys).startswith("Not yet")


def test_the_carried_weights_check(capsys):
    from scipy.spatial import cKDTree

    def nearest(vertices, body, weights, neighbours):
        distance, index = cKDTree(body).query(vertices, k=list(range(1, neighbours + 1)))
        return distance, index

    def carried(vertices, body, weights, neighbours):
        distance, index = nearest(vertices, body, weights, neighbours)
        share = 1 / distance
        return np.einsum("nk,nkj->nj", share / share.sum(1, keepdims=True), weights[index])

    E.check_carried_weights(carried)
    assert _said(capsys).startswith("Correct!")
    E.check_carried_weights(lambda v, b, w, k: w[nearest(v, b, w, k)[1]].mean(1))
    assert "not equally" in _said(capsys)
    E.check_carried_weights(lambda v, b, w, k: np.einsum("nk,nkj->nj", 1 / nearest(v, b, w, k)[0],
                                                         w[nearest(v, b, w, k)[1]]))
    assert "sum to 1" in _said(capsys)


def test_the_bone_heat_check(capsys):
    def heat_of(distance, owner, n_joints, power=2, ties=True):
        closest = distance.min(1)
        tied = distance <= closest[:, None] * (1 + 1e-6) if ties else distance == closest[:, None]
        if not ties:  # the first nearest bone alone
            tied = np.eye(distance.shape[1], dtype=bool)[distance.argmin(1)]
        nearest = np.zeros((len(distance), n_joints))
        for b, j in enumerate(owner):
            nearest[:, j] += tied[:, b] / tied.sum(1)
        return 1.0 / np.maximum(closest, 1e-4) ** power, nearest

    E.check_bone_heat(heat_of)
    assert _said(capsys).startswith("Correct!")
    E.check_bone_heat(lambda d, o, n: heat_of(d, o, n, power=1))
    assert "not its square" in _said(capsys)
    E.check_bone_heat(lambda d, o, n: heat_of(d, o, n, ties=False))
    assert "each gets half" in _said(capsys)
    E.check_bone_heat(lambda d, o, n: (heat_of(d, o, n)[0], np.eye(d.shape[1])[d.argmin(1)][:, :n]))
    assert _said(capsys).startswith("Not yet")
