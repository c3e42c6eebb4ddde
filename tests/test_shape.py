import numpy as np
import pytest
import torch

from zpt_lib import shape as S
from zpt_lib.checkpoints import CheckpointError

TINY = S.ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2)


def _sphere_data(sphere, rng):
    from zpt_lib.geometry import sample_occupancy

    v, f = sphere
    return sample_occupancy(v + [0, 0.5, 0], f, 3000, rng)


def test_fit_on_a_tiny_decoder_reduces_the_loss(sphere):
    torch.manual_seed(0)
    model = S.build_model(TINY)
    points, inside = _sphere_data(sphere, np.random.default_rng(0))
    code, history = S.fit_code(model, points, inside, S.FitSchedule(steps=60, batch=1000, lr=5e-2))
    assert code.shape == (8,)
    assert np.mean(history[-5:]) < np.mean(history[:5])
    assert all(p.requires_grad for p in model.parameters())  # the decoder is unfrozen afterwards


def test_losses_switch_off_and_parts_only_on_labelled():
    torch.manual_seed(0)
    model = S.build_model(TINY)
    x = torch.rand(2, 10, 3)
    codes = torch.zeros(2, 8)
    out = model(x, codes)
    inside = torch.tensor([[1] * 5 + [-1] * 5, [0] * 5 + [-1] * 5])
    parts = torch.tensor([[-1] * 5 + [3] * 5, [-1] * 5 + [4] * 5])
    labelled = torch.tensor([True, False])
    terms = S.shape_loss(out, x, inside, parts, labelled, codes, TINY)
    assert set(terms) == {"occupancy", "parts", "inverse", "code", "total"}
    no_inv = S.shape_loss(out, x, inside, parts, labelled, codes, S.ShapeConfig(**{**TINY.to_dict(), "w_inverse": 0}))
    assert "inverse" not in no_inv
    none_labelled = S.shape_loss(out, x, inside, parts, torch.tensor([False, False]), codes, TINY)
    assert "parts" not in none_labelled


def test_checkpoint_round_trip_is_strict_and_identical(tmp_path):
    torch.manual_seed(0)
    model = S.build_model(TINY)
    codes = torch.randn(3, 8)
    path = S.save_shape(tmp_path / "shape.pt", model, codes, {"n_codes": 3})
    loaded, loaded_codes, info = S.load_shape(path)
    x = torch.rand(1, 50, 3)
    with torch.no_grad():
        a = model(x, codes[:1])["occupancy"]
        b = loaded(x, loaded_codes[:1])["occupancy"]
    assert torch.equal(a, b) and torch.equal(codes, loaded_codes)
    assert info["config"]["hidden"] == 32 and info["commit"]


def test_checkpoint_of_another_architecture_names_the_keys(tmp_path):
    import json

    model = S.build_model(TINY)
    path = S.save_shape(tmp_path / "shape.pt", model, torch.zeros(2, 8), {"n_codes": 2})
    info = json.loads(path.with_suffix(".json").read_text())
    info["config"]["hidden"] = 64
    info["config"]["layers"] = 3
    path.with_suffix(".json").write_text(json.dumps(info))
    with pytest.raises(CheckpointError, match=r"another architecture[\s\S]*decoder\.first_x\.weight"):
        S.load_shape(path)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        S.load_shape(tmp_path / "missing.pt")


def test_parts_cover_every_vertex_and_reconstruction(sphere):
    model = S.build_model(TINY)
    v, f = sphere
    parts = S.predict_parts(model, torch.zeros(8), v)
    assert parts.shape == (len(v),) and parts.min() >= 0 and parts.max() < TINY.n_parts


def test_reconstruct_a_trained_sphere(sphere):
    torch.manual_seed(0)
    model = S.build_model(TINY)
    points, inside = _sphere_data(sphere, np.random.default_rng(1))
    code = torch.zeros(8, requires_grad=True)
    opt = torch.optim.Adam(list(model.parameters()) + [code], lr=1e-2)
    x, y = torch.as_tensor(points)[None], torch.as_tensor(inside, dtype=torch.float32)
    for _ in range(300):  # overfit the decoder to one sphere
        loss = torch.nn.functional.binary_cross_entropy_with_logits(model(x, code[None])["occupancy"][0], y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert S.occupancy_iou(model, code.detach(), points, inside) > 0.8
    verts, faces = S.reconstruct(model, code.detach(), resolution=32)
    radius = np.linalg.norm(verts - [0, 0.5, 0], axis=1)
    assert len(faces) > 100 and abs(np.median(radius) - 0.5) < 0.08


def test_train_shape_on_a_tiny_dataset(tmp_path):
    from data_gen import build as D
    from zpt_lib.train import ShapeTrainConfig, load_shape_data, train_shape

    spec = D.Profile(train_bodies=2, validation_bodies=1, clips_per_motion_train=1, clips_per_motion_test=1,
                     random_poses_train=5, random_poses_test=5, occupancy_points=2000, stylized_train=2)
    D.build(tmp_path / "data", spec=spec, preview=False, progress=False)
    data = load_shape_data(tmp_path / "data", surface_points=500)
    assert data.labelled.tolist() == [True, True, False, False]
    assert (data.surface_parts[2] == -1).all()  # stylized labels are never read
    more = load_shape_data(tmp_path / "data", surface_points=500, proportion_copies=1, occupancy_points=2000)
    assert more.labelled.tolist() == [True, True, True, True, False, False]
    assert more.names[1].endswith("#proportions0") and (more.surface_parts[1] >= 0).all()
    assert 0.05 < more.occupancy_inside[1].mean() < 0.6
    games = load_shape_data(tmp_path / "data", surface_points=500, game_copies=1, occupancy_points=2000)
    assert games.labelled.tolist() == [True, True, True, True, False, False]
    assert games.names[3] == "bodies/train/body_001.npz#game0" and (games.surface_parts[3] >= 0).all()
    assert 0.02 < games.occupancy_inside[3].mean() < 0.6
    cfg = ShapeTrainConfig(steps=30, characters_per_step=4, occupancy_points=256, surface_points=128, log_every=5)
    record = train_shape(data, TINY, cfg, out=tmp_path / "ck" / "shape.pt", progress=False)
    assert record["losses"][-1]["total"] < record["losses"][0]["total"]
    assert (tmp_path / "ck" / "shape.json").is_file() and (tmp_path / "ck" / "shape.loss.png").is_file()
    model, codes, info = S.load_shape(tmp_path / "ck" / "shape.pt")
    assert codes.shape == (4, 8) and info["n_codes"] == 4
    # fine-tuning it on the data with game-like copies: its decoder and its bodies' codes go on, the copies' start
    # afresh (a step size of 0 leaves every carried value as it was)
    from dataclasses import replace

    from zpt_lib.errors import ZptError

    again = train_shape(games, TINY, replace(cfg, lr=0.0, steps=2), progress=False, start_from=tmp_path / "ck" / "shape.pt")
    assert again["started_from"]["codes_carried"] == 4 and again["started_from"]["codes_new"] == 2
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), again["model"].state_dict().values()))
    assert torch.equal(again["codes"][[games.names.index(n) for n in data.names]], codes)
    with pytest.raises(ZptError, match="another configuration"):
        train_shape(games, replace(TINY, hidden=16), cfg, progress=False, start_from=tmp_path / "ck" / "shape.pt")
    # a copy is the same body only at the same place in the list (its seed holds its place): with game-like copies
    # added, body_001's proportioned copy moves and is another body, so its code starts afresh
    train_shape(more, TINY, replace(cfg, steps=2), out=tmp_path / "ck2" / "shape.pt", progress=False)
    both = load_shape_data(tmp_path / "data", surface_points=500, proportion_copies=1, game_copies=1,
                           occupancy_points=2000)
    assert both.names.index("bodies/train/body_001.npz#proportions0") != more.names.index("bodies/train/body_001.npz#proportions0")
    moved = train_shape(both, TINY, replace(cfg, lr=0.0, steps=2), progress=False, start_from=tmp_path / "ck2" / "shape.pt")
    assert moved["started_from"]["codes_carried"] == 5 and moved["started_from"]["codes_new"] == 3
    # the command line sizes the decoder (--hidden, --layers) and refuses a size below 1
    from zpt_lib.cli import main

    out = tmp_path / "ck3" / "shape.pt"
    assert main(["train", "shape", "--profile", "quick", "--data", str(tmp_path / "data"), "--steps", "2",
                 "--hidden", "24", "--layers", "3", "--out", str(out)]) == 0
    sized, _, _ = S.load_shape(out)
    assert (sized.config.hidden, sized.config.layers) == (24, 3) and sized.first_x.out_features == 24
    with pytest.raises(SystemExit):
        main(["train", "shape", "--data", str(tmp_path / "data"), "--hidden", "0"])


def test_a_copy_carries_its_code_only_where_it_and_its_source_stand_alike():
    from zpt_lib.train import carried_codes

    theirs = ["a", "a#proportions0", "a#proportions0#rest0", "b", "b#proportions0", "b#proportions0#rest0"]
    # game-like copies added: b's copies move; a#game0#... are new; a's copies keep their places
    mine = ["a", "a#proportions0", "a#proportions0#rest0", "a#game0", "b", "b#proportions0", "b#proportions0#rest0"]
    assert carried_codes(mine, theirs) == [(0, 0), (1, 1), (2, 2), (4, 3)]
    # a drawn-rest copy back at its old place whose source copy moved is another body
    shifted = ["a", "x", "a#proportions0", "a#proportions0#rest0"]
    assert carried_codes(shifted, ["a", "a#proportions0", "y", "a#proportions0#rest0"]) == [(0, 0)]


def test_fit_character_is_cached(sphere, tmp_path, monkeypatch):
    from zpt_lib.character import Character

    monkeypatch.setenv("ZPT_CACHE_DIR", str(tmp_path))
    v, f = sphere
    c = Character(v + [0, 0.5, 0], f, name="ball")
    model = S.build_model(TINY)
    schedule = S.FitSchedule(steps=5, batch=500, n_points=1000)
    first = S.fit_character(model, c, schedule)
    again = S.fit_character(model, c, schedule)
    assert not first.meta["cached"] and again.meta["cached"]
    assert np.array_equal(first.parts, again.parts) and np.allclose(first.code, again.code)
    assert first.parts.shape == (c.n_vertices,)
    other = S.fit_character(model, c, schedule, init=np.ones(8, np.float32))
    assert not other.meta["cached"]


def test_fit_starts_from_the_best_candidate(sphere):
    torch.manual_seed(0)
    model = S.build_model(TINY)
    points, inside = _sphere_data(sphere, np.random.default_rng(2))
    good, _ = S.fit_code(model, points, inside, S.FitSchedule(steps=80, batch=1000, lr=5e-2))
    candidates = torch.cat([torch.randn(7, 8) * 0.01, good[None]])  # near the unfitted start
    with torch.no_grad():
        term = model.point_term(torch.as_tensor(points)[None])
    # an untrained tiny decoder tells the candidates apart on 512 samples (not on 128, the shipped one's number)
    chosen = S._best_candidates(model, term, torch.as_tensor(inside, dtype=torch.float32), candidates,
                                torch.Generator().manual_seed(0), n_points=512)
    assert torch.equal(chosen, good[None])
    three = S._best_candidates(model, term, torch.as_tensor(inside, dtype=torch.float32), candidates,
                               torch.Generator().manual_seed(0), n_points=512, count=3)
    with torch.no_grad():
        losses = S._occupancy_loss(model, term, torch.as_tensor(inside, dtype=torch.float32), three, 0.0)
    assert three.shape == (3, 8) and torch.equal(three[0], good) and bool((losses[1:] >= losses[:-1]).all())
    schedule = S.FitSchedule(steps=2, batch=1000, lr=1e-6, lbfgs_steps=0, candidate_points=512)
    code, _ = S.fit_code(model, points, inside, schedule, init=candidates)
    assert torch.allclose(code, good, atol=1e-3)  # started from the good candidate


def test_the_race_of_starts_leaves_a_wrong_basin(sphere):
    torch.manual_seed(0)
    model = S.build_model(TINY)
    points, inside = _sphere_data(sphere, np.random.default_rng(2))
    bad = torch.full((8,), 4.0)  # far from every code a sphere needs
    candidates = bad.expand(5, 8).clone()  # best candidate and mean are both the bad code; zero is the third start
    schedule = S.FitSchedule(steps=60, batch=1000, lr=1e-2, race_steps=20, race_batch=500, lbfgs_steps=0)
    raced, history = S.fit_code(model, points, inside, schedule, init=candidates)
    alone, alone_history = S.fit_code(model, points, inside, schedule, init=bad)
    zero, zero_history = S.fit_code(model, points, inside, schedule, init=None)
    assert alone_history[-1] > zero_history[-1]  # the bad start is a worse basin here
    assert history[-1] < alone_history[-1]
    assert torch.linalg.norm(raced) < torch.linalg.norm(alone)  # it went on from the zero start


def test_the_lbfgs_polish_lowers_the_full_batch_loss(sphere):
    torch.manual_seed(0)
    model = S.build_model(TINY)
    with torch.no_grad():
        model.first_s.weight *= 20  # an untrained decoder barely reads its code; make it matter
    points, inside = _sphere_data(sphere, np.random.default_rng(2))
    adam_only = S.FitSchedule(steps=20, batch=500, lr=1e-2, lbfgs_steps=0)
    adam, _ = S.fit_code(model, points, inside, adam_only)
    polished, history = S.fit_code(model, points, inside, S.FitSchedule(**{**adam_only.__dict__, "lbfgs_steps": 30}))
    with torch.no_grad():
        term = model.point_term(torch.as_tensor(points)[None])
        y = torch.as_tensor(inside, dtype=torch.float32)
        loss_adam, loss_polished = (float(S._occupancy_loss(model, term, y, c[None], TINY.w_code))
                                    for c in (adam, polished))
    assert len(history) > 20  # the L-BFGS evaluations follow the Adam steps
    assert loss_polished < loss_adam - 1e-3, (loss_adam, loss_polished)


def test_a_polish_on_the_hardest_samples_is_about_as_good_and_never_worse_than_none(bodies):
    """``polish_points`` and ``polish_below`` on the shipped decoder and a validation body: the polish
    on the samples the code explains worst, or on those not yet explained, lowers the loss on every
    sample about as far as one on all of them, reports that loss last, and a polish on too few
    samples is undone rather than kept worse."""
    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.pipeline import load_models

    models = load_models()
    body = bodies[3]
    points, inside = sample_occupancy(body.vertices, body.faces, 4000, np.random.default_rng(0))
    every = {"n_points": 4000, "polish_points": 0, "polish_below": 0.0}
    fit = lambda **change: S.fit_code(models.shape, points, inside,  # noqa: E731
                                      S.FitSchedule(**{**S.FitSchedule().__dict__, **every, **change}),
                                      init=models.shape_codes)
    with torch.no_grad():
        term = models.shape.point_term(torch.as_tensor(points)[None])
        y = torch.as_tensor(inside, dtype=torch.float32)
    loss = lambda c: float(S._occupancy_loss(models.shape, term, y, c[None].detach(),  # noqa: E731
                                             models.shape.config.w_code))
    (adam, _), (full, _), (half, history), (few, _) = (fit(lbfgs_steps=0), fit(), fit(polish_points=2000),
                                                      fit(polish_points=20))
    unexplained, _ = fit(polish_below=1e-4)
    assert history[-1] == pytest.approx(loss(half), rel=1e-5)
    assert loss(full) < loss(adam) - 1e-3
    for polished in (half, unexplained):
        assert loss(polished) - loss(full) < 0.1 * (loss(adam) - loss(full)), (loss(adam), loss(full), loss(polished))
    assert loss(few) <= loss(adam) + 1e-6


def test_the_fit_schedule_follows_the_decoders_kind():
    from dataclasses import replace

    from zpt_lib.parts import QUADRUPED_PART_NAMES

    human = S.build_model(TINY)
    animal = S.build_model(replace(TINY, n_parts=len(QUADRUPED_PART_NAMES)))
    assert S.FitSchedule.for_decoder(human) == S.FitSchedule()
    assert S.FitSchedule.for_decoder(animal) == S.FitSchedule(**S.CATEGORY_FIT["quadruped"])
    assert S.FitSchedule.for_decoder(animal).race_candidates == 1 < S.FitSchedule().race_candidates
    assert S.FitSchedule.for_decoder(animal, lbfgs_steps=3).lbfgs_steps == 3
