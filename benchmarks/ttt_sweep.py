"""Choosing ``zpt_lib.ttt.TTTConfig`` on the validation pool: quality against seconds.

Stylized *validation* characters (``data_gen.stylized.pool_seeds("validation")``) x frames of
validation clips (``data_gen.poses.clip_seeds("validation")``), the shipped models; the test pools
are read only by ``zpt eval``. Each pair is tuned on its own (one pose, as ``zpt transfer`` does;
the seconds are that call's: TTT and the deformation of every vertex, this machine's threads).
Per character: mean PMD and ELS over its frames.

The rule, fixed before the run: a setting is *as good as* the current one (the category's defaults,
``TTTConfig.for_category``) when the 95% paired bootstrap interval (over characters) of its PMD
difference stays below +1% of the current PMD and that of its ELS difference above -0.002. The
chosen setting is the fastest one that is as good. Each setting is a JSON object of TTTConfig
fields over the category's current defaults; with none given, the candidates below are run.

    python benchmarks/ttt_sweep.py [--characters 12] [--skip 0] [--record NAME] [--category human|quadruped|hippo|clothed|game] ['{"steps": 6}' ...]

Result: ``benchmarks/results/ttt_sweep.json`` (``--record``: another name, as for the speed
candidates measured and not taken, ``ttt_sweep_rings.json``, ``_steps``, ``_layers``, the animals'
first sweep, ``ttt_sweep_quadruped.json``, the clothed humans' terms, ``ttt_sweep_clothed.json``, and the driving
body's joints, ``ttt_sweep_driving_joints{,_confirm,_clothed,_quadruped,_hippo}.json``, taken by its own rule: README; the plain
hippos' terms and weights, ``ttt_sweep_hippo_terms.json``, ``ttt_sweep_hippo_weights{,_stylized}.json``; one tuned head alone,
``ttt_sweep_heads.json``; the edge term's slack, ``ttt_sweep_slack_{clothed,hippo}.json``); the older, test-pool sweeps that set the defaults
before the validation pool existed are in ``benchmarks/results/ttt_sweep.txt``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

MARGINS = {"pmd_share": 0.01, "els": -0.002}
#: The categories posed with the animals' models and clips; the others are posed with the humans'.
ANIMALS = ("quadruped", "hippo")
CANDIDATES = [{}, {"steps": 6}, {"steps": 5}, {"edge_faces": 1000, "volume_pairs": 2000},
              {"edge_faces": 1000, "volume_pairs": 2000, "steps": 6}]


def validation_pairs(characters: int, frames: int, category: str = "human"):
    from benchmarks.shape_fit import validation_characters
    from data_gen import poses, quadruped_poses

    generator = quadruped_poses if category in ANIMALS else poses
    seed = poses.clip_seeds("validation", 2)[1]  # not the clip the shape-fit benchmark uses
    motions = list(generator.MOTIONS)
    rotations = np.stack([poses.euler_to_rotmat(generator.make_clip(motions[(2 * i + 1) % len(motions)], seed).euler[30])
                          .float().numpy() for i in range(frames)])
    return validation_characters(characters, category), rotations


def run_setting(change: dict | None, models, prepared, characters, rotations, codes) -> list:
    """Per character: mean PMD, ELS and seconds per pair under TTTConfig + ``change`` (None: no TTT)."""
    from zpt_lib import ttt as T
    from zpt_lib.metrics import els, pmd
    from zpt_lib.skeleton import pose_character

    cfg = None if change is None else T.TTTConfig.for_category(
        models.category, **{k: tuple(v) if isinstance(v, list) else v for k, v in change.items()})
    rows = []
    for character, ready in zip(characters, prepared):
        truth = pose_character(character, rotations)
        scores = []
        for i in range(len(codes)):
            start = time.perf_counter()
            params = None if cfg is None else T.fine_tune(models.field, ready.subject, models.driving_body,
                                                          codes[i:i + 1], cfg)[0]
            posed = T.deform_with(models.field, ready.subject, codes[i:i + 1], params)
            scores.append((pmd(posed, truth[i:i + 1]), els(posed, truth[i:i + 1], character.faces),
                           time.perf_counter() - start))
        pmds, elss, secs = np.asarray(scores).T
        rows.append({"character": character.name, "pmd": float(pmds.mean()), "els": float(elss.mean()),
                     "seconds": float(secs.mean())})
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12)
    parser.add_argument("--skip", type=int, default=0,
                        help="leave out the pool's first SKIP characters (a confirmation on characters a first run "
                             "did not see)")
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("settings", nargs="*", help="JSON objects of TTTConfig fields")
    parser.add_argument("--record", default="ttt_sweep", help="the record's name under benchmarks/results/")
    parser.add_argument("--category", default="human", choices=["human", "quadruped", "hippo", "clothed", "game"],
                        help="stylized validation humans (default), stylized hippos, plain hippos, clothed humans or game-like "
                             "characters, with the shipped models of that kind (clothed, game: the human ones)")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib.evaluate import without_rig
    from zpt_lib.metrics import paired_difference
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.prior import encode
    from zpt_lib.ttt import TTTConfig

    settings = [json.loads(s) for s in args.settings] or CANDIDATES
    if {} not in settings:
        settings = [{}] + settings  # the current defaults are the reference
    models = load_models(category="quadruped" if args.category in ANIMALS else "human")
    characters, rotations = validation_pairs(args.skip + args.characters, args.frames, args.category)
    characters = characters[args.skip:]
    codes = encode(models.prior, rotations)
    prepared = [prepare(without_rig(c), models) for c in tqdm(characters, desc="shape fits")]
    run_setting({}, models, prepared[:1], characters[:1], rotations[:1], codes[:1])  # warm up
    rows = {"no TTT": run_setting(None, models, prepared, characters, rotations, codes)}
    for change in tqdm(settings, desc="settings"):
        rows[json.dumps(change)] = run_setting(change, models, prepared, characters, rotations, codes)
    ref = rows["{}"]
    summary = {}
    for name, per in rows.items():
        mean = {k: float(np.mean([r[k] for r in per])) for k in ("pmd", "els", "seconds")}
        diff = {k: paired_difference([r[k] for r in per], [r[k] for r in ref]) for k in ("pmd", "els")}
        good = (name != "no TTT" and diff["pmd"]["interval"][1] <= MARGINS["pmd_share"] * np.mean([r["pmd"] for r in ref])
                and diff["els"]["interval"][0] >= MARGINS["els"])
        summary[name] = {"mean": mean, "vs_current": diff, "as_good": bool(good)}
    chosen = min((k for k, s in summary.items() if s["as_good"]), key=lambda k: summary[k]["mean"]["seconds"])
    written = record(args.record, {
        "pool": {"human": "stylized validation characters", "quadruped": "stylized validation hippos",
                 "hippo": "plain validation hippos",
                 "clothed": "clothed validation humans", "game": "game-like validation characters"}[args.category] + " x validation clip frames",
        "category": args.category, "characters": args.characters, "skipped": args.skip,
        "frames": args.frames, "torch_threads": torch.get_num_threads(), "margins": MARGINS,
        "current": asdict(TTTConfig.for_category(models.category)), "summary": summary, "chosen": chosen, "per_character": rows})
    print(f"{'setting':58s} {'PMD':>6s} {'ELS':>7s} {'s/pair':>7s}   vs current: PMD, ELS")
    for name, s in summary.items():
        m, d = s["mean"], s["vs_current"]
        (p_low, p_high), (e_low, e_high) = d["pmd"]["interval"], d["els"]["interval"]
        verdict = "  <- chosen" if name == chosen else "  as good" if s["as_good"] else ""
        print(f"{name:58s} {m['pmd']:6.3f} {m['els']:7.4f} {m['seconds']:7.3f}   "
              f"[{p_low:+.3f}, {p_high:+.3f}] [{e_low:+.4f}, {e_high:+.4f}]{verdict}")
    print("written", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
