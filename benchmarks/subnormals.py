"""Subnormal gradients: what they cost the shape fit and TTT, and what scaling the backward pass saves.

A mean loss over thousands of fitted points has per-point gradients far below 1e-38 (subnormal
floats), and x86 arithmetic on subnormals is slow. ``zpt_lib.gradients.scaled_backward`` runs the
backward pass at 2^24 times the loss and divides back (exact: a power of two). This script
measures, on a stylized *validation* character of about 5k vertices, this machine's threads:

* one matrix product of the fit's backward pass (the gradient arriving at F's third layer,
  10,000 x 128, times its weight) as it comes and multiplied by 2^24: the same product, the
  operands' magnitude apart; and the share of subnormal entries in that gradient;
* the L-BFGS polish of the shape fit (``zpt_lib.shape._polish``) with plain and scaled backward;
* one pose's test-time training (``zpt_lib.ttt.fine_tune``) with plain and scaled backward;

each as the median of interleaved repeats, and checks the two give the same result.

    python benchmarks/subnormals.py      # -> benchmarks/results/subnormals.json
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def _median_seconds(runs: dict, repeats: int) -> dict:
    """Interleaved repeats of each named callable: machine noise falls on all alike."""
    seconds = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            seconds[name].append(time.perf_counter() - start)
    return {name: float(np.median(s)) for name, s in seconds.items()}


def _scaling(on: bool):
    """Set ``zpt_lib.gradients.SCALE`` to 2^24 (on) or 1 (plain backward)."""
    from zpt_lib import gradients

    gradients.SCALE = 2.0 ** 24 if on else 1.0


def main() -> int:
    import torch

    from benchmarks.speed import validation_character
    from zpt_lib import shape
    from zpt_lib.evaluate import without_rig
    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.ttt import fine_tune

    models = load_models()
    character = validation_character(5000)
    points, inside = sample_occupancy(character.vertices, character.faces, 10_000, np.random.default_rng(0))
    schedule = shape.FitSchedule()
    code, _ = shape.fit_code(models.shape, points, inside, shape.FitSchedule(**{**schedule.__dict__, "lbfgs_steps": 0}),
                             init=models.shape_codes)
    model = models.shape
    for p in model.parameters():
        p.requires_grad_(False)
    with torch.no_grad():
        point_term = model.point_term(torch.as_tensor(points, dtype=torch.float32)[None])
    y = torch.as_tensor(inside, dtype=torch.float32)

    # the gradient arriving at F's third linear layer in one backward pass of the polish's loss
    arriving = []
    layer = [m for m in model.F if isinstance(m, torch.nn.Linear)][2]
    hook = layer.register_full_backward_hook(lambda m, gin, gout: arriving.append(gout[0].detach().reshape(-1, 128)))
    start = code[None].clone().requires_grad_(True)
    shape._occupancy_loss(model, point_term, y, start, model.config.w_code).sum().backward()
    hook.remove()
    grad, weight = arriving[0].contiguous(), layer.weight.detach().contiguous()
    lifted = grad * 2.0 ** 24
    subnormal = float(((grad != 0) & (grad.abs() < torch.finfo(torch.float32).tiny)).float().mean())
    product = _median_seconds({"as it comes": lambda: grad @ weight, "times 2^24": lambda: lifted @ weight}, 200)

    codes = {}

    def polish(scaled: bool):
        _scaling(scaled)
        codes[scaled] = shape._polish(model, point_term, y, code[None], schedule.lbfgs_steps, [])

    polished = _median_seconds({"plain": lambda: polish(False), "scaled": lambda: polish(True)}, 8)
    for p in model.parameters():
        p.requires_grad_(True)

    prepared = prepare(without_rig(character), models)
    pose = np.random.default_rng(0).normal(size=(1, models.prior.config.latent_dim)).astype(np.float32) * 0.5
    tuned = {}

    def tune(scaled: bool):
        _scaling(scaled)
        tuned[scaled] = fine_tune(models.field, prepared.subject, models.driving_body, pose)[0]

    ttt = _median_seconds({"plain": lambda: tune(False), "scaled": lambda: tune(True)}, 8)
    _scaling(True)
    same_code = float((codes[True] - codes[False]).abs().max())
    same_heads = max(float((tuned[True][k] - tuned[False][k]).abs().max()) for k in tuned[True])
    metrics = {
        "character": {"name": character.name, "vertices": character.n_vertices},
        "torch_threads": torch.get_num_threads(),
        "backward_product": {"shape": list(grad.shape), "subnormal_share": subnormal, "seconds": product,
                             "slowdown": product["as it comes"] / product["times 2^24"]},
        "polish_seconds": polished, "polish_max_code_difference": same_code,
        "ttt_seconds": ttt, "ttt_max_head_difference": same_heads,
    }
    print(f"backward product 10,000 x 128: {product['as it comes'] * 1e3:.2f} ms as it comes "
          f"({100 * subnormal:.1f}% subnormal), {product['times 2^24'] * 1e3:.2f} ms times 2^24")
    print(f"L-BFGS polish: {polished['plain']:.3f} s plain, {polished['scaled']:.3f} s scaled "
          f"(codes differ by at most {same_code:.2g})")
    print(f"one pose's TTT: {ttt['plain']:.3f} s plain, {ttt['scaled']:.3f} s scaled "
          f"(tuned heads differ by at most {same_heads:.2g})")
    print("written", record("subnormals", metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
