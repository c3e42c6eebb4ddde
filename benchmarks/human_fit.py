"""Does a human body fit this mesh at all? The rest estimate's own distance, on human and non-human validation characters.

The rest estimate (:func:`zpt_lib.rest.estimate_rest`) stretches and poses the driving body, a human, until its
surface covers the character's, and reads the character's rest off the body's arms. On a mesh no human body covers
(a quadruped given to the human models by mistake, a ball on two legs) that reading means nothing, yet the poses are
turned from it. This records the fit's final symmetric chamfer distance (:attr:`zpt_lib.rest.RestEstimate.chamfer`,
normalised units: the character is 1 tall) on every human validation pool (the round-5 pools of
``benchmarks/carried_parts.py``: game-like, stylized, clothed, their A-posed copies, the two real shape-training
characters and their A-posed copies) and on non-human validation characters: the animals' validation pools (plain
and stylized hippos) handed to the human models, as a user who forgot ``--category quadruped`` would. The test pools
and the real suite are not read.

The rule, written before the run (session 35): the threshold is the largest distance on any human validation
character times 1.2 (room for humans unlike the pools'); the check is worth a gate on the test suites (rest read as
our T-pose where the distance is above it, ``zpt_lib.rest.HUMAN_FIT_CHAMFER``) only if it flags at least 80% of the
non-human validation characters.

    python benchmarks/human_fit.py [--characters 40] [--record human_fit]   # -> benchmarks/results/NAME.json

Session 35 (2-core AMD EPYC, 206 human and 80 non-human validation characters, 3 minutes, the humans' fits cached;
``human_fit.json``): **they separate with room to spare**. The humans' distances run from 0.023 (clothed) to 0.0785
(an A-posed game-like character; medians 0.032 clothed, 0.050 stylized, 0.053 game-like, 0.060 game-aposed, 0.041
real), the animals' from 0.147 (stylized hippos; median 0.188) and 0.182 (hippos; median 0.218). The threshold,
0.0942, flags all 80 non-humans and no human: worth a gate (``benchmarks/eval_compare.py``, session 35).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

#: the room over the largest human distance, and the share of non-humans the check must flag
MARGIN, FLAGGED = 1.2, 0.8


def main(argv=None) -> int:
    from tqdm.auto import tqdm

    from benchmarks.carried_parts import aposed_cases
    from benchmarks.joint_fit import validation_cases
    from benchmarks.shape_fit import validation_characters
    from zpt_lib import evaluate as E
    from zpt_lib.pipeline import load_models
    from zpt_lib.rest import estimate_rest

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=40, help="characters per generated validation pool")
    parser.add_argument("--record", default="human_fit")
    args = parser.parse_args(argv)
    models = load_models()
    cases, _ = validation_cases(args.characters, 1, models.prior)
    humans = [(pool, c) for pool, c, *_ in cases] + [(pool, c) for pool, c, _ in aposed_cases(args.characters)]
    others = [(pool, c) for pool, kind in (("hippo", "hippo"), ("stylized-hippo", "quadruped"))
              for c in validation_characters(args.characters, kind)]
    rows = []
    for human, group in ((True, humans), (False, others)):
        for pool, character in tqdm(group, desc="humans" if human else "non-humans", unit="character"):
            bare = E.without_rig(character)
            estimate = estimate_rest(bare.vertices, bare.faces, models.driving_body, models.prior)
            rows.append({"pool": pool, "character": character.name, "human": human, "chamfer": float(estimate.chamfer)})
    pools = {pool: {"human": next(r["human"] for r in rows if r["pool"] == pool),
                    **{k: float(f(values)) for k, f in (("min", np.min), ("median", np.median), ("max", np.max))}}
             for pool in dict.fromkeys(r["pool"] for r in rows)
             for values in [[r["chamfer"] for r in rows if r["pool"] == pool]]}
    threshold = MARGIN * max(r["chamfer"] for r in rows if r["human"])
    non_humans = [r for r in rows if not r["human"]]
    flagged = float(np.mean([r["chamfer"] > threshold for r in non_humans]))
    verdict = {"threshold": threshold, "non_humans_flagged": flagged, "worth_a_gate": flagged >= FLAGGED,
               "rule": f"threshold = {MARGIN} x the largest human validation distance; worth a gate when it flags "
                       f">= {FLAGGED:.0%} of the non-human validation characters"}
    for pool, p in pools.items():
        print(f"{pool:16s} {'human' if p['human'] else 'other':5s} chamfer min {p['min']:.4f} median {p['median']:.4f} "
              f"max {p['max']:.4f}")
    print(f"threshold {threshold:.4f}: flags {flagged:.0%} of the non-humans; worth a gate: {verdict['worth_a_gate']}")
    print("wrote", record(args.record, {"characters_per_pool": args.characters, "pools": pools, "verdict": verdict,
                                        "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
