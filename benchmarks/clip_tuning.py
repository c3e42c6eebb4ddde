"""Choosing how a clip is tuned once (``transfer_clip(..., ttt_once=True)``) on the validation pool.

The per-frame path tunes a copy of M's heads for every frame; the fast path must stay within 2% of
its PMD and ELS (``benchmarks/speed.py``). Rounds 1-3 (the script as of commit ed3b817) tuned one
shared copy per group of similar frames: more steps (``clip_tuning_round1.json``), groups
(``clip_tuning_round2.json``: two groups and 9 steps within 1% on 50-frame clips) and more tuning
frames (``clip_tuning_round3.json``: on 100-frame clips up to 9% worse, a fast kick, whatever the
frames). Round 4 (this script) tunes *key frames* spread over the clip's poses
(``zpt_lib.ttt.key_poses``) exactly as the per-frame path tunes a frame, and poses every frame with a
blend of the keys' heads (``zpt_lib.ttt.key_pose_weights``): settings are the number of keys and the
blend's softness (0: the nearest key's heads). Characters: stylized *validation* characters that
``benchmarks/speed.py`` does not use (after its first 40 seeds), one validation clip each, 100
frames; per clip PMD and ELS of each setting against the per-frame path, seconds, and how much the
vertices jerk from frame to frame (mean |x[t+1] - 2 x[t] + x[t-1]|; reported, not part of the rule).

The rule, fixed before the run: a setting is *good* when its PMD ratio to the per-frame path is
at most 1.02 on every clip and its ELS ratio at least 0.98; the chosen setting is the cheapest
good one (fewest keys, then the smoothest); if none is good, the library's setting stays.

    python benchmarks/clip_tuning.py [--clips 6]    # -> benchmarks/results/clip_tuning.json
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

#: {name: (key frames, softness)}; the first is the library's setting.
SETTINGS = {"12 keys, soft 1": (12, 1.0), "12 keys, nearest": (12, 0.0), "8 keys, soft 1": (8, 1.0),
            "16 keys, soft 1": (16, 1.0)}
FRAMES = 100
MOTIONS = ("walk", "squat", "kick", "dance", "wave", "jump")


def clips(count: int, frames: int = FRAMES) -> list:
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


def jerk(posed) -> float:
    """Mean distance a vertex's path bends from one frame to the next: |x[t+1] - 2 x[t] + x[t-1]|."""
    return float(np.linalg.norm(posed[2:] - 2 * posed[1:-1] + posed[:-2], axis=-1).mean())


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
    from zpt_lib.ttt import CLIP_KEYS, CLIP_SOFTNESS

    assert next(iter(SETTINGS.values())) == (CLIP_KEYS, CLIP_SOFTNESS), "the first setting is the library's"
    models = load_models()
    rows = []
    for character, motion, rotations in tqdm(clips(args.clips), desc="validation clips"):
        prepared = prepare(without_rig(character), models)
        codes, truth = encode(models.prior, rotations), pose_character(character, rotations)
        row = {"character": character.name, "vertices": character.n_vertices, "motion": motion,
               "ground_truth_jerk": jerk(truth)}
        runs = {"per frame": (False, None, None)} | {name: (True, *setting) for name, setting in SETTINGS.items()}
        for name, (once, keys, softness) in runs.items():
            start = time.perf_counter()
            posed = transfer_clip(prepared, codes, models=models, progress=False, frame="normalised", ttt_once=once,
                                  ttt_keys=keys, ttt_softness=softness)
            row[name] = {"seconds": time.perf_counter() - start, "pmd": pmd(posed, truth),
                         "els": els(posed, truth, character.faces), "jerk": jerk(posed)}
        for name in runs:
            row[name]["pmd_ratio"] = row[name]["pmd"] / row["per frame"]["pmd"]
            row[name]["els_ratio"] = row[name]["els"] / row["per frame"]["els"]
        rows.append(row)
    summary = {}
    for name, (keys, softness) in SETTINGS.items():
        ratios = [r[name]["pmd_ratio"] for r in rows]
        els_ratios = [r[name]["els_ratio"] for r in rows]
        summary[name] = {"keys": keys, "softness": softness, "pmd_ratio_max": max(ratios),
                         "pmd_ratio_mean": float(np.mean(ratios)), "els_ratio_min": min(els_ratios),
                         "seconds_mean": float(np.mean([r[name]["seconds"] for r in rows])),
                         "jerk_ratio_mean": float(np.mean([r[name]["jerk"] / r["per frame"]["jerk"] for r in rows])),
                         "good": max(ratios) <= 1.02 and min(els_ratios) >= 0.98}
    per_frame_seconds = float(np.mean([r["per frame"]["seconds"] for r in rows]))
    good = [k for k, s in summary.items() if s["good"]]
    chosen = min(good, key=lambda k: (summary[k]["keys"], summary[k]["jerk_ratio_mean"]), default=next(iter(SETTINGS)))
    print(f"per frame: {per_frame_seconds:.1f} s on average")
    print(f"{'setting':18s} {'PMD ratio max':>14s} {'mean':>6s} {'ELS ratio min':>14s} {'jerk ratio':>11s} {'seconds':>8s}")
    for name, s in summary.items():
        print(f"{name:18s} {s['pmd_ratio_max']:14.3f} {s['pmd_ratio_mean']:6.3f} {s['els_ratio_min']:14.3f} "
              f"{s['jerk_ratio_mean']:11.3f} {s['seconds_mean']:8.1f}" + ("  good" if s["good"] else ""))
    print(f"chosen: {chosen}" + ("" if good else " (none good: the library's setting stays)"))
    print("written", record("clip_tuning", {
        "pool": "stylized validation characters from seed 40 of the pool, validation clips (second seed), 100 frames",
        "torch_threads": torch.get_num_threads(), "rule": "PMD ratio <= 1.02 on every clip, ELS ratio >= 0.98",
        "round": 4, "per_frame_seconds_mean": per_frame_seconds, "summary": summary, "chosen": chosen,
        "any_good": bool(good), "per_clip": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
