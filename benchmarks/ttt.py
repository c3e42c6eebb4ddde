"""Test-time training: what it buys (PMD/ELS, each term removed) and what it costs (seconds).

* Accuracy: unseen generated stylized test characters (GT rig used only for the GT) x frames of
  held-out motion clips; the shipped models, the character prepared as any new one (shape code
  fitted, parts predicted). Methods on the same pairs: ``ours`` (TTT), ``ours_no_ttt``,
  ``ours_no_volume`` / ``ours_no_edge`` / ``ours_no_driving`` (that TTT term switched off), and
  the do-nothing reference (the rest mesh). TTT must improve ELS and not worsen PMD.
* Speed, on this machine's CPU threads: seconds per pair unbatched (B = 1) and batched (B = 8),
  and a 100-frame clip onto a prepared character (TTT on, batches of 8), scored against its GT,
  with our 6 steps and with the paper's 20. Targets: at most 1 s per pair; at most 60 s for the
  clip.

    python benchmarks/ttt.py [--characters 10] [--poses 8]

Writes benchmarks/results/ttt.json.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

METHODS = {"ours": {}, "ours_no_volume": {"w_volume": 0.0}, "ours_no_edge": {"w_edge": 0.0},
           "ours_no_driving": {"w_driving": 0.0}}


def accuracy(models, characters, rotations, codes) -> dict:
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import prepare
    from zpt_lib.skeleton import pose_character
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    rows = {m: {"pmd": [], "els": []} for m in ["do_nothing", "ours_no_ttt", *METHODS]}
    for c in characters:
        prepared = prepare(c, models)
        gt = pose_character(c, rotations)
        results = {"do_nothing": np.broadcast_to(c.vertices, gt.shape),
                   "ours_no_ttt": deform_with(models.field, prepared.subject, codes)}
        for name, change in METHODS.items():
            params, _ = fine_tune(models.field, prepared.subject, models.driving_body, codes,
                                  replace(TTTConfig(), **change))
            results[name] = deform_with(models.field, prepared.subject, codes, params)
        for name, posed in results.items():
            rows[name]["pmd"].append(pmd(posed, gt))
            rows[name]["els"].append(els(posed, gt, c.faces))
    pairs = len(characters) * len(codes)
    return {m: {"pmd": float(np.mean(v["pmd"])), "els": float(np.mean(v["els"])), "pairs": pairs}
            for m, v in rows.items()}


def speed(models, character, codes, clip_rotations, clip_codes) -> dict:
    """Seconds per pair (B = 1 and B = 8) and per 100-frame clip, the clip also scored against its
    GT, with our schedule (6 steps) and the paper's step count (20)."""
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import prepare, transfer_clip
    from zpt_lib.skeleton import pose_character
    from zpt_lib.ttt import TTTConfig, fine_tune

    prepared = prepare(character, models)
    cfg = TTTConfig()
    fine_tune(models.field, prepared.subject, models.driving_body, codes[:1], cfg)  # warm-up
    t = time.perf_counter()
    for i in range(8):
        fine_tune(models.field, prepared.subject, models.driving_body, codes[i:i + 1], cfg)
    unbatched = (time.perf_counter() - t) / 8
    t = time.perf_counter()
    fine_tune(models.field, prepared.subject, models.driving_body, codes[:8], cfg)
    batched = (time.perf_counter() - t) / 8
    out = {"seconds_per_pair": unbatched, "seconds_per_pair_batched": batched,
           "character_vertices": character.n_vertices, "ttt_steps": cfg.steps}
    gt = pose_character(character, clip_rotations)
    for key, steps in (("clip_100_frames", cfg.steps), ("clip_100_frames_20_steps", 20)):
        t = time.perf_counter()
        posed = transfer_clip(prepared, clip_codes, ttt=True, batch=8, models=models, progress=False,
                              ttt_config=replace(cfg, steps=steps), frame="normalised")
        out[f"{key}_seconds"] = time.perf_counter() - t
        out[f"{key}_pmd"], out[f"{key}_els"] = pmd(posed, gt), els(posed, gt, character.faces)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--characters", type=int, default=10)
    parser.add_argument("--poses", type=int, default=8, help="held-out clip frames per character")
    args = parser.parse_args(argv)

    import torch

    from data_gen import stylized as sty
    from data_gen.poses import MOTIONS, clip_seeds, euler_to_rotmat, make_clip
    from zpt_lib.pipeline import load_models
    from zpt_lib.prior import encode
    from zpt_lib.train import held_out_clip_poses

    torch.manual_seed(0)
    models = load_models()
    frames = held_out_clip_poses(1)
    pick = np.linspace(0, len(frames) - 1, args.poses).round().astype(int)
    rotations = euler_to_rotmat(frames[pick]).float().numpy()
    codes = encode(models.prior, rotations)
    characters = [sty.make_stylized(sty.sample_recipe(s, "test")) for s in sty.pool_seeds("test", args.characters)]
    metrics = {"stylized": accuracy(models, characters, rotations, codes)}
    clip = make_clip("walk", clip_seeds("test", 1)[0], n_frames=100)
    clip_rotations = clip.rotations().float().numpy()
    clip_codes = encode(models.prior, clip_rotations)
    metrics["speed"] = speed(models, characters[0], clip_codes[::12][:8], clip_rotations, clip_codes)
    metrics["speed"]["torch_threads"] = torch.get_num_threads()
    metrics["motions"] = list(MOTIONS)
    path = record("ttt", metrics)
    print(f"{'method':<18}{'PMD':>8}{'ELS':>8}")
    for name, row in metrics["stylized"].items():
        print(f"{name:<18}{row['pmd']:>8.2f}{row['els']:>8.3f}")
    s = metrics["speed"]
    print(f"TTT per pair {s['seconds_per_pair']:.2f} s (target 1 s), batched {s['seconds_per_pair_batched']:.2f} s; "
          f"100-frame clip {s['clip_100_frames_seconds']:.1f} s (target 60 s; PMD {s['clip_100_frames_pmd']:.2f}, "
          f"ELS {s['clip_100_frames_els']:.3f}), with 20 steps {s['clip_100_frames_20_steps_seconds']:.1f} s "
          f"(PMD {s['clip_100_frames_20_steps_pmd']:.2f}, ELS {s['clip_100_frames_20_steps_els']:.3f})")
    print("wrote", path)


if __name__ == "__main__":
    main()
