"""Choosing how a clip is tuned once (``transfer_clip(..., ttt_once=True)``) on the validation pool.

A clip tuned once shares one copy of M's tuned heads over its frames, tuned on up to
``zpt_lib.ttt.TUNING_POSES`` of them; the per-frame path tunes a copy per frame. Round 1 tried
more steps of the shared tuning (``clip_tuning_round1.json``: none kept every clip within 2%, the
squat stayed off); round 2 (``clip_tuning_round2.json``) tried a copy per group of similar frames
(``transfer_clip(..., ttt_groups=k)``), the same 10 tuning frames shared among the groups: two groups
and 9 steps kept all six clips within 1%, but a 100-frame clip of ``speed.py`` came out at 1.023;
round 3 (the default) runs 100-frame clips and tries more tuning frames (``ttt_frames``). The fast path
must stay within 2% of the per-frame path's PMD and ELS (``benchmarks/speed.py``). This script
compares step counts of the shared tuning on stylized *validation* characters and validation
clips that ``benchmarks/speed.py`` does not use (the characters after its first 40 seeds, one
motion each, 50 frames; 100 in round 3), per clip: PMD and ELS of each setting against the per-frame path, and
seconds.

The rule, fixed before the run: a setting is *good* when its PMD ratio to the per-frame path is
at most 1.02 on every clip and its ELS ratio at least 0.98; the chosen setting is the cheapest
good one; if none is good, the current one stays.

    python benchmarks/clip_tuning.py [--clips 6] [--round 1|2|3]    # -> benchmarks/results/clip_tuning.json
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


def settings(round_: int) -> dict:
    """{name: (steps, groups, tuning frames)} of the tuned-once settings compared; the first is the
    current one. Round 3 runs on 100-frame clips (rounds 1 and 2: 50 frames)."""
    if round_ == 1:
        return {f"once, {s} steps": (s, 1, 10) for s in STEPS}
    if round_ == 2:
        return {"once, 6 steps": (6, 1, 10), "once, 2 groups": (6, 2, 10), "once, 3 groups": (6, 3, 10),
                "once, 2 groups, 9 steps": (9, 2, 10)}
    return {"2 groups, 9 steps, 10 frames": (9, 2, 10), "16 frames": (9, 2, 16), "20 frames": (9, 2, 20)}


#: Frames per clip in each round.
FRAMES = {1: 50, 2: 50, 3: 100}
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
    parser.add_argument("--round", type=int, default=3, choices=[1, 2, 3])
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
    for character, motion, rotations in tqdm(clips(args.clips, FRAMES[args.round]), desc="validation clips"):
        prepared = prepare(without_rig(character), models)
        codes, truth = encode(models.prior, rotations), pose_character(character, rotations)
        row = {"character": character.name, "vertices": character.n_vertices, "motion": motion}
        runs = {"per frame": (False, 6, 1, 10)} | {name: (True, *setting) for name, setting in settings(args.round).items()}
        for name, (once, steps, groups, frames) in runs.items():
            start = time.perf_counter()
            posed = transfer_clip(prepared, codes, models=models, ttt_config=replace(TTTConfig(), steps=steps),
                                  progress=False, frame="normalised", ttt_once=once, ttt_groups=groups,
                                  ttt_frames=frames)
            row[name] = {"seconds": time.perf_counter() - start, "pmd": pmd(posed, truth),
                         "els": els(posed, truth, character.faces)}
        for name in runs:
            row[name]["pmd_ratio"] = row[name]["pmd"] / row["per frame"]["pmd"]
            row[name]["els_ratio"] = row[name]["els"] / row["per frame"]["els"]
        rows.append(row)
    summary = {}
    for name, (steps, groups, frames) in settings(args.round).items():
        ratios = [r[name]["pmd_ratio"] for r in rows]
        els_ratios = [r[name]["els_ratio"] for r in rows]
        summary[name] = {"steps": steps, "groups": groups, "tuning_frames": frames, "pmd_ratio_max": max(ratios), "pmd_ratio_mean": float(np.mean(ratios)),
                         "els_ratio_min": min(els_ratios), "seconds_mean": float(np.mean([r[name]["seconds"] for r in rows])),
                         "good": max(ratios) <= 1.02 and min(els_ratios) >= 0.98}
    good = [s for s in summary.values() if s["good"]]
    current = next(iter(settings(args.round)))
    cost = lambda s: s["steps"] * s["tuning_frames"]  # noqa: E731  (a step costs in proportion to its frames)
    chosen = min((k for k, s in summary.items() if s["good"]), key=lambda k: cost(summary[k]), default=current)
    print(f"{'setting':16s} {'PMD ratio max':>14s} {'mean':>6s} {'ELS ratio min':>14s} {'seconds':>8s}")
    for name, s in summary.items():
        print(f"{name:16s} {s['pmd_ratio_max']:14.3f} {s['pmd_ratio_mean']:6.3f} {s['els_ratio_min']:14.3f} "
              f"{s['seconds_mean']:8.1f}" + ("  good" if s["good"] else ""))
    print(f"chosen: {chosen}" + ("" if good else " (none good: the current setting stays)"))
    print("written", record({1: "clip_tuning_round1", 2: "clip_tuning_round2", 3: "clip_tuning"}[args.round], {
        "pool": "stylized validation characters from seed 40 of the pool, validation clips (second seed)",
        "torch_threads": torch.get_num_threads(), "rule": "PMD ratio <= 1.02 on every clip, ELS ratio >= 0.98",
        "round": args.round, "summary": summary, "chosen": chosen, "any_good": bool(good), "per_clip": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
