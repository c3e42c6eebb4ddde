"""Do game-like training characters help? The shipped models against a candidate folder, on the validation pools.

A candidate is a folder with ``shape_human.pt``, ``pose_human.pt`` and ``driving_body_human.npz``
trained another way (first: the shape decoder with ``--game-copies 2``, ``data_gen.game``, and a pose
field on its features). Both folders pose the same pairs with the whole method, as ``zpt eval`` does
(shape fit, rest estimate, pose field, test-time training; ``evaluate.posed_by_methods``):

* ``game``: game-like *validation* characters (``data_gen.game.pool_seeds("validation")``: the
  training kinds, unseen seeds), the pool the change is meant for;
* ``stylized``: stylized validation characters (``benchmarks.shape_fit.validation_characters``),
  where it must not cost;

each x frames of validation clips (``benchmarks.ttt_sweep.validation_pairs``). Per character: PMD,
ELS and part accuracy; per pool, the paired difference candidate - shipped with its 95% bootstrap
interval over characters. The test pools and the real suite are not read.

The rule, fixed before the run: the candidate is better when on the game pool its PMD difference
interval lies below 0, on the stylized pool the interval of its PMD difference stays below a share
of the shipped PMD, and on neither pool is its part accuracy lower by more than a margin (the
interval's lower end above it).

The first rule (session 15, records of the first four candidates): +2% of the stylized PMD and -1
point. On 24 characters a paired PMD interval is about +-17% of the mean wide and a parts interval
about +-2 points, so only a candidate measurably *better* on the stylized pool could pass it: a
margin narrower than the noise is not a "does not cost" test but a "must win" one. The second rule
(``RULE``, written in session 19 before the run it first judged, the fourth candidate's decoder with
a 7,000-step field) keeps the game pool's test and makes the stylized one non-inferiority at half
the issue's own bound for the generated suites (1.2 x today's): the interval's upper end below +10%
of the shipped PMD, and parts not lower by more than 3 points. Under it the four candidates measured
before would all still fail (their stylized upper ends +27% to +45% of the shipped PMD).

    python benchmarks/game_training.py --candidate checkpoints/experiments/game [--characters 12] [--frames 4]
        [--target game|suited]

``--target suited`` (session 40, written before its first run, for a candidate trained with suited copies, ``zpt
train shape --suited-copies``): the pool the change is meant for is then the suited validation pool
(``data_gen.game.sample_suited_recipe``, astronaut-like, unseen seeds); the same rule, the suited pool in the game
pool's place, and the game-like pool joins the stylized one as a pool where it must not cost (upper end of the PMD
interval below +10% of the shipped PMD on each; parts not lower by more than 3 points on any of the three).
Result (``game_training_suited.json``, ``--candidate checkpoints/experiments/suited --target suited``): **better by
the rule**, suited PMD -0.80 [-1.03, -0.58] (lower on 12 of 12), game-like -0.05 [-0.12, +0.01], stylized -0.04
[-0.17, +0.10]; parts +15.7, +1.1, +0.8 points; ELS higher on all three.

Result: ``benchmarks/results/game_training.json`` (``--record`` another name).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from tqdm.auto import tqdm  # noqa: E402

from benchmarks._record import record  # noqa: E402

METHODS = ("ours", "ours_no_ttt")
RULE = {"game_pmd_below": 0.0, "stylized_pmd_share_below": 0.10, "parts_points_above": -3.0}


def validation_pools(characters: int, frames: int, target: str = "game") -> tuple[dict, np.ndarray]:
    """The target pool first, then the pools where the candidate must not cost."""
    from benchmarks.shape_fit import validation_characters
    from benchmarks.ttt_sweep import validation_pairs

    stylized_chars, rotations = validation_pairs(characters, frames)
    pools = {target: validation_characters(characters, target)}
    if target != "game":
        pools["game"] = validation_characters(characters, "game")
    return {**pools, "stylized": stylized_chars}, rotations


def measure(ctx, character, rotations) -> dict:
    """PMD and ELS of each method and the part accuracy, for one character and one folder's models."""
    from zpt_lib import evaluate as E
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    bare = E.without_rig(character)
    prepared = E.prepare_for(ctx, bare)
    codes = encode(ctx.models.prior, rotations)
    scores = E.score(E.posed_by_methods(ctx, bare, codes, METHODS, prepared), pose_character(character, rotations),
                     character.faces)
    return {**scores, "parts": E._part_accuracy(E.predicted_parts(ctx, bare, prepared), character.parts)["ours"]}


def paired(rows: list, key: str, method: str | None) -> dict:
    from zpt_lib.metrics import paired_difference

    value = (lambda r, f: r[f][method][key]) if method else (lambda r, f: r[f][key])
    diff = paired_difference([value(r, "candidate") for r in rows], [value(r, "shipped") for r in rows])
    return {**diff, "shipped": float(np.mean([value(r, "shipped") for r in rows])),
            "candidate": float(np.mean([value(r, "candidate") for r in rows]))}


def main(argv=None) -> int:
    from zpt_lib.evaluate import Context
    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--candidate", required=True, help="a folder of human checkpoints trained another way")
    parser.add_argument("--characters", type=int, default=12, help="validation characters per pool")
    parser.add_argument("--frames", type=int, default=4, help="validation clip frames per character")
    parser.add_argument("--record", default="game_training", help="results/NAME.json")
    parser.add_argument("--target", default="game", choices=["game", "suited"],
                        help="the validation pool the candidate is meant for (the others: must not cost)")
    args = parser.parse_args(argv)
    folders = {"shipped": Path(DEFAULT_CHECKPOINTS), "candidate": Path(args.candidate)}
    contexts = {name: Context.load(folder) for name, folder in folders.items()}
    pools, rotations = validation_pools(args.characters, args.frames, args.target)
    rows = {pool: [] for pool in pools}
    with tqdm(total=sum(map(len, pools.values())), desc="validation characters") as bar:
        for pool, characters in pools.items():
            for character in characters:
                rows[pool].append({"character": character.name,
                                   **{name: measure(ctx, character, rotations) for name, ctx in contexts.items()}})
                bar.update()
    summary = {pool: {"pmd": {m: paired(r, "pmd", m) for m in METHODS}, "els": {m: paired(r, "els", m) for m in METHODS},
                      "parts": paired(r, "parts", None)} for pool, r in rows.items()}
    target_pmd = summary[args.target]["pmd"]["ours"]
    verdict = {f"{args.target} PMD lower": target_pmd["interval"][1] < RULE["game_pmd_below"]}
    for pool in pools:
        if pool != args.target:
            pmd = summary[pool]["pmd"]["ours"]
            verdict[f"{pool} PMD within +{RULE['stylized_pmd_share_below']:.0%}"] = \
                pmd["interval"][1] < RULE["stylized_pmd_share_below"] * pmd["shipped"]
    verdict[f"parts not lower by {-RULE['parts_points_above']:g} points"] = \
        all(summary[p]["parts"]["interval"][0] > RULE["parts_points_above"] for p in pools)
    verdict["candidate better"] = all(verdict.values())
    for pool, s in summary.items():
        for key in ("pmd", "els"):
            d = s[key]["ours"]
            print(f"{pool:9s} {key}: shipped {d['shipped']:.3f}, candidate {d['candidate']:.3f}, "
                  f"difference {d['mean']:+.3f} [{d['interval'][0]:+.3f}, {d['interval'][1]:+.3f}]")
        d = s["parts"]
        print(f"{pool:9s} parts: shipped {d['shipped']:.1f}%, candidate {d['candidate']:.1f}%, "
              f"difference {d['mean']:+.1f} [{d['interval'][0]:+.1f}, {d['interval'][1]:+.1f}]")
    print(verdict)
    path = record(args.record, {"folders": {k: str(v) for k, v in folders.items()}, "rule": RULE,
                                "target": args.target,
                                "pools": f"{args.characters} validation characters of each of {', '.join(pools)} "
                                         f"x {args.frames} validation clip frames",
                                "summary": summary, "verdict": verdict, "rows": rows})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
