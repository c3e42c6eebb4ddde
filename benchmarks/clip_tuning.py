"""Choosing how a clip is tuned once (``transfer_clip(..., ttt_once=True)``) on the validation pool.

A clip tuned once shares one copy of M's tuned heads over its frames, tuned on up to
``zpt_lib.ttt.TUNING_POSES`` of them; the per-frame path tunes a copy per frame. The fast path
must stay within 2% of the per-frame path's PMD and ELS (``benchmarks/speed.py``). This script
compares step counts of the shared tuning on stylized *validation* characters and validation
clips that ``benchmarks/speed.py`` does not use (the characters after its first 40 seeds, one
motion each, 50 frames), per clip: PMD and ELS of each setting against the per-frame path, and
seconds.

The rule, fixed before the run: a setting is *good* when its PMD ratio to the per-frame path is
at most 1.02 on every clip and its ELS ratio at least 0.98; the chosen setting is the cheapest
good one; if none is good, the current one stays.

    python benchmarks/clip_tuning.py [--clips 6]     # -> benchmarks/results/clip_tuning.json
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

STEPS = (6, 9, 12)
MOTIONS = ("walk", "squat", "kick", "dance", "wave", "jump")


def clips(count: int, frames: int = 50) -> list:
    """(character, motion, joint rotations (frames, J, 3, 3)) on validation characters under 10k
    vertices, from seed 40 of the pool on (``benchmarks/speed.py`` reads the first ones)."""
    from data_gen import stylized
    from data_gen.poses import clip_seeds, euler_to_rotmat, make_clip

    out = []
    for seed in stylized.pool_seeds("validation", 200)[40:]:
        character = stylized.make_stylized(stylized.sample_recipe(seed, "validation"))
        if character.n_vertices > 10_000:
            continue
        motion = MOTIONS[len(out) % len(MOTIONS)]
        clip = make_clip(motion, clip_seeds("validation", 2)[1], n_frames=frames)
        out.append((character, motion, euler_to_rotmat(clip.euler).float().numpy()))
        if len(out) == count:
            break
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clips", type=int, default=6)
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib.evaluate import without_rig
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import load_models, prepare, transfer_clip
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character
    from zpt_lib.ttt import TTTConfig

    models = load_models()
    rows = []
    for character, motion, rotations in tqdm(clips(args.clips), desc="validation clips"):
        prepared = prepare(without_rig(character), models)
        codes, truth = encode(models.prior, rotations), pose_character(character, rotations)
        row = {"character": character.name, "vertices": character.n_vertices, "motion": motion}
        settings = {"per frame": (False, TTTConfig())} | {f"once, {s} steps": (True, replace(TTTConfig(), steps=s))
                                                           for s in STEPS}
        for name, (once, cfg) in settings.items():
            start = time.perf_counter()
            posed = transfer_clip(prepared, codes, models=models, ttt_config=cfg, progress=False,
                                  frame="normalised", ttt_once=once)
            row[name] = {"seconds": time.perf_counter() - start, "pmd": pmd(posed, truth),
                         "els": els(posed, truth, character.faces)}
        for name in settings:
            row[name]["pmd_ratio"] = row[name]["pmd"] / row["per frame"]["pmd"]
            row[name]["els_ratio"] = row[name]["els"] / row["per frame"]["els"]
        rows.append(row)
    summary = {}
    for steps in STEPS:
        name = f"once, {steps} steps"
        ratios = [r[name]["pmd_ratio"] for r in rows]
        els_ratios = [r[name]["els_ratio"] for r in rows]
        summary[name] = {"steps": steps, "pmd_ratio_max": max(ratios), "pmd_ratio_mean": float(np.mean(ratios)),
                         "els_ratio_min": min(els_ratios), "seconds_mean": float(np.mean([r[name]["seconds"] for r in rows])),
                         "good": max(ratios) <= 1.02 and min(els_ratios) >= 0.98}
    good = [s for s in summary.values() if s["good"]]
    chosen = min(good, key=lambda s: s["steps"])["steps"] if good else TTTConfig().steps
    print(f"{'setting':16s} {'PMD ratio max':>14s} {'mean':>6s} {'ELS ratio min':>14s} {'seconds':>8s}")
    for name, s in summary.items():
        print(f"{name:16s} {s['pmd_ratio_max']:14.3f} {s['pmd_ratio_mean']:6.3f} {s['els_ratio_min']:14.3f} "
              f"{s['seconds_mean']:8.1f}" + ("  good" if s["good"] else ""))
    print(f"chosen: {chosen} steps" + ("" if good else " (none good: the current setting stays)"))
    print("written", record("clip_tuning", {
        "pool": "stylized validation characters from seed 40 of the pool, validation clips (second seed)",
        "torch_threads": torch.get_num_threads(), "rule": "PMD ratio <= 1.02 on every clip, ELS ratio >= 0.98",
        "summary": summary, "chosen_steps": chosen, "any_good": bool(good), "per_clip": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
