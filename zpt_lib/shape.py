"""Shape understanding (paper Sec. 3.1; design 4.1): an occupancy auto-decoder with parts.

For a query point ``x`` and a character's shape code ``s``:

* ``F([x, s]) -> e``: the point's embedding;
* ``O(e) -> occupancy`` (a logit), ``P(e) -> K part logits``;
* ``Q([s, e]) -> x``: the *inverse constraint*, which makes ``e`` keep where the point is, so that
  unlabelled stylized characters cannot collapse to "same occupancy, same embedding".

Training (:func:`shape_loss`) uses occupancy BCE on every character, part cross-entropy on the
labelled bodies only, and inverse reconstruction on every character; each term has a weight in
:class:`ShapeConfig` (0 switches it off, e.g. for the "without inverse constraint" ablation).
Codes are auto-decoded (DeepSDF): one learnt vector per training character, initialised small
and regularised. A new character is fitted by :func:`fit_code`: the decoder frozen, only its
code optimised against occupancy samples.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from zpt_lib.gradients import scaled_backward
from zpt_lib.parts import K


@dataclass
class ShapeConfig:
    code_dim: int = 64
    hidden: int = 128
    embed_dim: int = 64
    layers: int = 4
    n_parts: int = K
    n_frequencies: int = 6
    w_occupancy: float = 1.0
    w_parts: float = 1.0
    w_inverse: float = 1.0
    w_code: float = 1e-4
    code_init_std: float = 0.01

    def to_dict(self) -> dict:
        return asdict(self)


def positional_encoding(x, n_frequencies: int):
    """``[x, sin(2^k pi x), cos(2^k pi x)]`` for k < n_frequencies (Fourier features)."""
    import torch

    feats = [x]
    for k in range(n_frequencies):
        feats += [torch.sin((2.0 ** k) * np.pi * x), torch.cos((2.0 ** k) * np.pi * x)]
    return torch.cat(feats, dim=-1)


def build_model(config: ShapeConfig):
    """The decoder F, O, P, Q as one torch module (:class:`zpt_lib.nets.ShapeDecoder`; codes live outside it)."""
    from zpt_lib.nets import ShapeDecoder

    return ShapeDecoder(config)


def shape_loss(out: dict, points, inside, parts, labelled, codes, config: ShapeConfig) -> dict:
    """The training loss terms (each already weighted) and their sum under ``"total"``.

    points (B, N, 3); inside (B, N) bool or -1 where unknown (surface points); parts (B, N) long,
    -1 where unlabelled; labelled (B,) bool; codes (B, d).
    """
    import torch.nn.functional as Fn

    terms = {}
    has_occ = inside >= 0
    if config.w_occupancy > 0:
        terms["occupancy"] = config.w_occupancy * Fn.binary_cross_entropy_with_logits(
            out["occupancy"][has_occ], inside[has_occ].float())
    label_mask = (parts >= 0) & labelled[:, None]
    if config.w_parts > 0 and label_mask.any():
        terms["parts"] = config.w_parts * Fn.cross_entropy(out["parts"][label_mask], parts[label_mask])
    if config.w_inverse > 0:
        terms["inverse"] = config.w_inverse * ((out["inverse"] - points) ** 2).sum(-1).mean()
    terms["code"] = config.w_code * (codes ** 2).sum(-1).mean()
    terms["total"] = sum(terms.values())
    return terms


# ---------------------------------------------------------------------------------------------
# A new character: fit its code with the decoder frozen, then read its parts
# ---------------------------------------------------------------------------------------------

@dataclass
class FitSchedule:
    """How a new code is fitted: ``steps`` Adam steps of ``batch`` points, then ``lbfgs_steps``
    L-BFGS iterations on all ``n_points`` samples at once.

    With candidate codes as the start, the first ``race_steps`` Adam steps fit several starts side
    by side (the ``race_candidates`` candidates that explain the samples best, the zero code, the
    candidates' mean) and the one with the lowest occupancy loss goes on alone: a fit can settle in
    a wrong basin (a right arm read as the head, parts right on 20% of the vertices), and its loss
    says so. The Adam phase only has to find the
    basin; inside it, a code of 64 numbers with an exact full-batch gradient is a small smooth
    problem where a quasi-Newton step goes much further than an Adam step
    (benchmarks/results/fit_starts.txt).

    The schedule was chosen on the validation pool (``benchmarks/shape_fit.py``, 16 stylized
    characters, a rule fixed before each run: part accuracy, occupancy IoU and PMD downstream
    within their margins, paired intervals). First 40 race steps instead of the 60 chosen on test
    characters (``shape_fit_first.json``); then each of 30 race steps, a 40-step polish, 128
    samples to compare the candidates on and a race batch of 1,000 was as good alone
    (``shape_fit_round1.json``), and all four together too (``shape_fit.json``): 1.2 s instead of
    1.9 s. A 25-step polish or 5,000 samples lowered IoU measurably.

    Round 3 (``--round 3``) polished on fewer samples, on the 16 validation humans
    (``shape_fit_round3.json``) and, with ``--category quadruped``, 16 validation hippos
    (``shape_fit_round3_quadruped.json``). Leaving out the samples already explained to a loss below
    1e-4 (``polish_below``) is as good on both, and 20% faster on the humans (1.56 s a fit instead of
    1.94 s); below 1e-3, or only the 5,000 samples explained worst (``polish_points``), was as good on
    the humans and faster still, but not on the hippos (PMD up to +0.08; parts -3.5 points, that
    polish raising the loss on every sample and being undone). ``polish_below=1e-4`` is the
    default (the notebooks re-recorded with it: three of their checks had moved past their
    tolerances, notebooks 06 and 07b).

    Round 5 (``shape_fit_round5_*.json``) added a second fit from the zero code (150 steps at 5e-3)
    and kept the one with the lower loss: no measurable difference with the shipped decoder, better
    with a game-like candidate decoder whose quick fits land in wrong basins, at 2.5 times the
    seconds; not the default (the README's game-like section).

    Round 6 (``shape_fit_round6_*.json``, 24 characters, its rule written before the runs) raced the
    8 best candidates instead of the best one alone, with half the race batch (500 points a start
    and step): under the shipped decoder as good (PMD +0.003 [-0.004, +0.012]; parts, IoU within
    0.2 point, 0.001), under the game-like candidate better (PMD -0.32 [-0.86, -0.005], IoU +0.023;
    stylized_validation_35023 8.36 -> 1.99, its parts 71.5% -> 95.7%: the right basin's start was
    only fifth by candidate loss, and the race's loss finds it), at 2.0 s a fit instead of 1.8 s. It
    is the default for humans (``race_candidates=8``, ``race_batch=500``). On 16 stylized validation
    hippos (``shape_fit_round6_quadruped.json``) it was not as good (PMD +0.13 [-0.05, +0.44]: one
    animal's lower-loss fit posed worse), so the animal decoder keeps round 5's race
    (:data:`CATEGORY_FIT`, :meth:`for_decoder`).
    """

    steps: int = 30
    batch: int = 4000
    lr: float = 1e-2
    final_lr_share: float = 1.0
    n_points: int = 10_000
    race_steps: int = 30
    race_batch: int = 500  # points per start and step during the race
    lbfgs_steps: int = 40
    candidate_points: int = 128  # samples the candidate codes are compared on
    race_candidates: int = 8  # how many of the best candidates race beside the zero code and the mean
    polish_points: int = 0  # the polish's samples: the ones the code explains worst (0: all)
    polish_below: float = 1e-4  # samples explained to a loss below this are left out of the polish (0: none)

    @classmethod
    def for_decoder(cls, model, **changes) -> "FitSchedule":
        """The defaults for a decoder's kind (:data:`CATEGORY_FIT`; an animal decoder has the 18
        quadruped parts), with ``changes`` over them."""
        from zpt_lib.parts import QUADRUPED_PART_NAMES

        category = "quadruped" if model.config.n_parts == len(QUADRUPED_PART_NAMES) else "human"
        return cls(**{**CATEGORY_FIT[category], **changes})


#: Each decoder kind's changes to the defaults above: animals keep round 5's race (the best candidate
#: alone beside zero and the mean, 1,000 points a start), not as good on hippos in round 6.
CATEGORY_FIT = {"human": {}, "quadruped": {"race_candidates": 1, "race_batch": 1000}}


PAPER_SCHEDULE = FitSchedule(steps=2000, batch=2000, lr=5e-3, final_lr_share=1.0, n_points=10_000, race_steps=0,
                             lbfgs_steps=0)


def fit_code(model, points, inside, schedule: FitSchedule | None = None, init=None, seed: int = 0,
             progress: bool = False):
    """Optimise one shape code (d,) against occupancy samples; the decoder stays frozen.

    ``init`` is a start code (d,), or candidate codes (n, d) (pass the training codes): the fit
    then races three starts, the candidate that explains the samples best, the zero code and the
    candidates' mean, for ``schedule.race_steps`` steps, and goes on from the one whose loss is
    lowest (see :class:`FitSchedule`); an L-BFGS polish on all samples ends it. The first layer's
    point term is computed once for all samples (the decoder does not change), so each step costs
    the rest of the network only. Returns ``(code, loss_history)``, the Adam steps' losses
    followed by those of the L-BFGS evaluations. ``progress``: a progress bar over the steps.
    ``schedule``: None is the decoder kind's default (:meth:`FitSchedule.for_decoder`).
    """
    import torch
    from tqdm.auto import tqdm

    schedule = schedule or FitSchedule.for_decoder(model)
    cfg = model.config
    bar = tqdm(total=schedule.steps + (schedule.lbfgs_steps > 0), desc="fitting the shape code", unit="step",
               disable=not progress, leave=False)
    gen = torch.Generator().manual_seed(seed)
    x = torch.as_tensor(points, dtype=torch.float32)[None]
    y = torch.as_tensor(inside, dtype=torch.float32)
    for p in model.parameters():
        p.requires_grad_(False)
    with torch.no_grad():
        point_term = model.point_term(x)
    init = torch.zeros(cfg.code_dim) if init is None else torch.as_tensor(init, dtype=torch.float32)
    if init.dim() == 2:  # candidate codes (e.g. the training codes): race the best ones, zero and their mean
        best = _best_candidates(model, point_term, y, init, gen, schedule.candidate_points, schedule.race_candidates)
        starts = torch.cat([best, torch.zeros(1, cfg.code_dim), init.mean(0, keepdim=True)])
        starts = starts if schedule.race_steps > 0 else starts[:1]
    else:
        starts = init[None]
    code = starts.clone().requires_grad_(True)  # (S, d): each start is fitted on its own
    opt = torch.optim.Adam([code], lr=schedule.lr)
    lr_at = lambda step: schedule.lr * (schedule.final_lr_share + (1 - schedule.final_lr_share) *  # noqa: E731
                                        0.5 * (1 + np.cos(np.pi * step / max(1, schedule.steps))))
    history, race = [], []
    n = x.shape[1]
    for step in range(schedule.steps):
        if step == schedule.race_steps and len(code) > 1:  # the start with the lowest recent loss goes on
            code = _race_winner(code, race).requires_grad_(True)
            opt = torch.optim.Adam([code], lr=schedule.lr)
        for group in opt.param_groups:
            group["lr"] = lr_at(step)
        batch = schedule.race_batch if len(code) > 1 else schedule.batch
        idx = torch.randint(n, (min(batch, n),), generator=gen)
        per_start = _occupancy_loss(model, point_term[:, idx], y[idx], code, cfg.w_code)
        opt.zero_grad()
        scaled_backward(per_start.sum(), [code])  # a sum: every start gets exactly its own gradient
        opt.step()
        race.append(per_start.detach())
        history.append(float(per_start.detach().min()))
        bar.update()
    code = _race_winner(code, race) if len(code) > 1 else code.detach()
    if schedule.lbfgs_steps > 0:
        bar.set_postfix_str("L-BFGS polish")
        code = _polish(model, point_term, y, code, schedule.lbfgs_steps, history, schedule.polish_points,
                       schedule.polish_below)
        bar.update()
    bar.close()
    for p in model.parameters():
        p.requires_grad_(True)
    return code[0], history


def _occupancy_loss(model, point_term, inside, codes, w_code: float, share: float = 1.0):
    """Per code (S,): occupancy BCE at the points (whose first-layer term is given) + code penalty.
    ``share``: the points' share of all samples (their mean BCE counts that much)."""
    logit = _logits(model, point_term, codes)
    return share * _bce(logit, inside).mean(1) + w_code * (codes ** 2).sum(1)


def _logits(model, point_term, codes):
    return model.O(model.F(point_term + model.first_s(codes)[:, None, :]))[..., 0]


def _bce(logit, inside):
    import torch.nn.functional as Fn

    return Fn.binary_cross_entropy_with_logits(logit, inside.expand_as(logit), reduction="none")


def _polish(model, point_term, inside, code, steps: int, history: list, points: int = 0, below: float = 0.0):
    """``steps`` L-BFGS iterations on one code (1, d); appends each loss evaluation.

    ``points`` > 0: only the samples whose loss is highest at the start are looked at; ``below`` > 0:
    only those whose loss is at least that (both: the stricter). Their BCE is weighted by their
    share of all samples; the loss on every sample is appended at the end, and should the polish
    have raised it, the code from before the polish is kept. After the Adam steps about half of the
    samples are already explained to within 1e-4: their terms (and gradients) hardly change in the
    few steps the polish moves the code, and leaving them out saves a part of its cost."""
    import torch

    every_sample, start = (point_term, inside), code
    share = 1.0
    if points > 0 or below > 0:
        with torch.no_grad():
            loss = _bce(_logits(model, point_term, code), inside)[0]
        keep = torch.ones_like(loss, dtype=torch.bool)
        if below > 0:
            keep &= loss >= below
        if 0 < points < int(keep.sum()):
            keep[:] = False
            keep[loss.topk(points).indices] = True
        if not keep.all():
            share = float(keep.sum()) / len(keep)
            point_term, inside = point_term[:, keep], inside[keep]
    code = code.clone().requires_grad_(True)
    opt = torch.optim.LBFGS([code], lr=1.0, max_iter=steps, history_size=10, line_search_fn="strong_wolfe",
                            tolerance_grad=1e-9, tolerance_change=1e-12)

    def closure():
        opt.zero_grad()
        loss = _occupancy_loss(model, point_term, inside, code, model.config.w_code, share).sum()
        scaled_backward(loss, [code])
        history.append(float(loss.detach()))
        return loss

    opt.step(closure)
    if share == 1.0:
        return code.detach()
    with torch.no_grad():  # on every sample: the loss reported last; a polish that raised it is undone
        before, after = (float(_occupancy_loss(model, *every_sample, c, model.config.w_code).sum())
                         for c in (start, code))
    history.append(min(before, after))
    return code.detach() if after <= before else start


def _race_winner(codes, losses):
    """The code (1, d) of the start whose loss was lowest over the last 10 steps."""
    import torch

    best = int(torch.stack(losses[-10:]).mean(0).argmin()) if losses else 0
    return codes.detach()[best:best + 1].clone()


def _best_candidates(model, point_term, inside, candidates, gen, n_points: int, count: int = 1, chunk: int = 64):
    """The ``count`` candidate codes (count, d) with the lowest occupancy loss on a few of the samples,
    best first (a cheap multi-start: a good start saves most of the steps a fit from the mean code needs)."""
    import torch

    idx = torch.randperm(point_term.shape[1], generator=gen)[:n_points]
    pt, y = point_term[:, idx], inside[idx]
    with torch.no_grad():
        losses = [_occupancy_loss(model, pt, y, candidates[start:start + chunk], 0.0)
                  for start in range(0, len(candidates), chunk)]
    return candidates[torch.cat(losses).argsort()[:count]]


def predict(model, code, points, chunk: int = 32768) -> dict:
    """Occupancy probability (N,) and part logits (N, K) at ``points`` for one code."""
    import torch

    code = torch.as_tensor(code, dtype=torch.float32)[None]
    occ, parts = [], []
    with torch.no_grad():
        for start in range(0, len(points), chunk):
            x = torch.as_tensor(np.asarray(points[start:start + chunk]), dtype=torch.float32)[None]
            e = model.embed(x, code)
            occ.append(torch.sigmoid(model.O(e)[0, :, 0]))
            parts.append(model.P(e)[0])
    return {"occupancy": torch.cat(occ).numpy(), "parts": torch.cat(parts).numpy()}


def predict_parts(model, code, vertices) -> np.ndarray:
    """A part label (N,) for every vertex of a character's own mesh."""
    return predict(model, code, vertices)["parts"].argmax(1).astype(np.int64)


def occupancy_iou(model, code, points, inside) -> float:
    """IoU of predicted (p > 1/2) and true occupancy over the given points."""
    pred = predict(model, code, points)["occupancy"] > 0.5
    inside = np.asarray(inside, bool)
    union = (pred | inside).sum()
    return float((pred & inside).sum() / union) if union else 1.0


def reconstruct(model, code, resolution: int = 64, lo=(-0.6, -0.05, -0.6), hi=(0.6, 1.05, 0.6)):
    """The surface the code describes: marching cubes on the predicted occupancy at 1/2."""
    from skimage.measure import marching_cubes

    axes = [np.linspace(a, b, resolution) for a, b in zip(lo, hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3).astype(np.float32)
    occ = predict(model, code, grid)["occupancy"].reshape(resolution, resolution, resolution)
    if occ.max() < 0.5 or occ.min() > 0.5:
        raise ValueError("the code describes no surface (occupancy never crosses 1/2 in the box)")
    spacing = [(b - a) / (resolution - 1) for a, b in zip(lo, hi)]
    verts, faces, _, _ = marching_cubes(occ, level=0.5, spacing=spacing)
    return (verts + np.asarray(lo)).astype(np.float32), faces.astype(np.int64)


@dataclass
class CharacterFit:
    """What fitting a character yields: its code, a part per vertex, and how long it took."""

    code: np.ndarray
    parts: np.ndarray
    seconds: float
    final_loss: float
    meta: dict = field(default_factory=dict)


def mesh_hash(vertices, faces) -> str:
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(vertices, np.float32).tobytes())
    h.update(np.ascontiguousarray(faces, np.int64).tobytes())
    return h.hexdigest()[:16]


def model_hash(model) -> str:
    h = hashlib.sha1()
    for k, v in sorted(model.state_dict().items()):
        h.update(k.encode())
        h.update(v.detach().cpu().numpy().tobytes())
    return h.hexdigest()[:16]


def fit_character(model, character, schedule: FitSchedule | None = None, init=None, seed: int = 0,
                  cache: bool = True, progress: bool = False) -> CharacterFit:
    """Occupancy samples, code fit and a part per vertex, for one character; cached on disk by
    mesh and decoder hash (``.cache/shape_fits``), since it runs once per character.
    ``schedule``: None is the decoder kind's default. ``progress``: a progress bar over the fit's steps."""
    from zpt_lib.config import cache_dir
    from zpt_lib.geometry import sample_occupancy

    schedule = schedule or FitSchedule.for_decoder(model)
    settings = hashlib.sha1(repr((sorted(schedule.__dict__.items()), seed,
                                  None if init is None else np.asarray(init, np.float32).tobytes())).encode())
    key = f"{mesh_hash(character.vertices, character.faces)}-{model_hash(model)}-{settings.hexdigest()[:10]}"
    path = cache_dir("shape_fits") / f"{key}.npz"
    if cache and path.is_file():
        with np.load(path) as z:
            return CharacterFit(z["code"], z["parts"], float(z["seconds"]), float(z["final_loss"]), {"cached": True})
    start = time.perf_counter()
    points, inside = sample_occupancy(character.vertices, character.faces, schedule.n_points,
                                      np.random.default_rng(seed))
    code, history = fit_code(model, points, inside, schedule, init=init, seed=seed, progress=progress)
    parts = predict_parts(model, code, character.vertices)
    seconds = time.perf_counter() - start
    fit = CharacterFit(code.numpy(), parts, seconds, history[-1], {"cached": False})
    if cache:
        from zpt_lib.io import atomic_path

        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, code=fit.code, parts=parts, seconds=seconds, final_loss=fit.final_loss)
    return fit


# ---------------------------------------------------------------------------------------------
# Checkpoints
# ---------------------------------------------------------------------------------------------

def save_shape(path, model, codes, info: dict):
    """Save the decoder and the training codes (``codes`` (n, d) tensor) with ``info``."""
    from zpt_lib.checkpoints import save_checkpoint

    state = {f"decoder.{k}": v for k, v in model.state_dict().items()}
    state["codes"] = codes.detach().cpu()
    return save_checkpoint(path, state, {"config": model.config.to_dict(), **info})


def load_shape(path):
    """Load a shape checkpoint: returns ``(decoder, codes (n, d) tensor, info)``."""
    from zpt_lib.checkpoints import CheckpointError, load_state, read_info
    from zpt_lib.nets import ShapeCheckpoint

    info = read_info(path)
    try:
        config = ShapeConfig(**info["config"])
    except TypeError as err:
        raise CheckpointError(f"{path}: its config does not describe a shape decoder ({err})") from err
    model = build_model(config)
    holder = ShapeCheckpoint(model, int(info.get("n_codes", 0)))
    load_state(holder, path)
    model.eval()
    return model, holder.codes.clone(), info
