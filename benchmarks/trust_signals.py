"""Which source failed, when the shape decoder's parts and the fitted skeleton's disagree? A diagnosis.

``prepare(parts="auto")`` (:func:`zpt_lib.parts.parts_trusting_bones`) takes the skeleton's parts alone where the
two agree on fewer than 60% of a character's vertices. On the validation pools of ``benchmarks/carried_parts.py``'s
round 4 every such disagreement was the decoder's failure; on the test suites (session 34's gate,
``eval_trust_bones.json``) twice it was the bones' (a stylized character the decoder read 96.5% right fell to
52.0%). A tie-breaker has to say which of the two misread the character. This records, per validation character
of round 4's pools (A-posed copies included), what each source could be judged by without GT: the shape fit's own
final occupancy loss (:class:`zpt_lib.shape.CharacterFit`, high where the code settled in a wrong basin), the joint
fit's final chamfer distance (:class:`zpt_lib.joint_fit.JointFit`, high where the fitted body does not cover the
mesh), and their agreement, beside each source's part accuracy. No rule is chosen here, and the test pools and
the real suite are not read.

    python benchmarks/trust_signals.py [--characters 12] [--record trust_signals]   # -> benchmarks/results/NAME.json

Session 34 (2-core AMD EPYC, 66 characters, 40 s, the fits cached): 30 characters disagree (agreement below 60%),
and on 29 of them the decoder is the one that failed (the exception: an A-posed stylized character, decoder 52.1%,
bones 42.0%), so the validation pools hold almost no case of the test suites' other failure, and no tie-breaker can
be chosen on them as they are. The shape fit's loss is higher where the two disagree (median 0.45, from 0.29 to
0.56, against 0.24, from 0.11 to 0.44), but it is also high on every game-like and real character the decoder reads
well (0.33 to 0.44): it tells a hard shape, not a wrong basin. The joint fit's chamfer barely differs (0.046
against 0.037, overlapping). A validation case where the bones fail while the decoder reads the character well
(the joint fit misplaced) is what the next rule needs first.

With the whole pools (``--characters 40 --record trust_signals_40``, 206 characters, 10 minutes) that case is there:
89 characters disagree, and on 12 the bones are the ones that failed, 5 of them T-posed game-like characters the
decoder reads well (game_validation_105012, 105014, 105017, 105031, 105033: decoder 77-87%, bones 40-57%, agreement
35-52%). Round 4's 12 characters a pool did not include them: over the 40 game-like ones the rule of 0.6 gains +0.6
points on the mean but costs one character 37 points, the test suites' pattern. The shape fit's loss does not tell
them apart on the game-like pool (median 0.34 where the two disagree, 0.35 where they agree). A tie-breaker is to be
chosen on these 40-character pools.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

#: round 4's rule, which this diagnoses: the bones taken where the two agree on less than this share of the
#: whole mesh (``parts="auto"`` now reads the arms: ``benchmarks/carried_parts.py``, round 5)
ROUND4_BELOW = 0.6


def signals(models, character, truth) -> dict:
    """One character's part accuracies (decoder, bones alone) and the signals a rule could read."""
    from benchmarks.carried_parts import decoder_probabilities, skeleton_heat
    from zpt_lib import evaluate as E
    from zpt_lib.metrics import part_accuracy
    from zpt_lib.parts import parts_from_weights
    from zpt_lib.pipeline import prepare
    from zpt_lib.shape import fit_character

    bare = E.without_rig(character)
    ready = prepare(bare, models)
    fit = fit_character(models.shape, bare, init=models.shape_codes)  # the fit prepare ran (cached)
    decoder = decoder_probabilities(models, ready).argmax(1)
    bones = parts_from_weights(skeleton_heat(models, bare, ready), models.prior.config.joint_names)
    return {"decoder": part_accuracy(decoder, truth), "bones": part_accuracy(bones, truth),
            "agreement": float(100 * (decoder == bones).mean()), "shape_fit_loss": float(fit.final_loss),
            "joint_fit_chamfer": float(ready.joint_fit.chamfer)}


def main(argv=None) -> int:
    from tqdm.auto import tqdm

    from benchmarks.carried_parts import aposed_cases, gt_parts
    from benchmarks.joint_fit import validation_cases
    from zpt_lib import evaluate as E
    from zpt_lib.pipeline import load_models
    from zpt_lib.train import REAL_SHAPE_TRAINING

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--record", default="trust_signals")
    args = parser.parse_args(argv)
    models = load_models()
    real_parts = {c.name: c.parts for c in E.real_characters(REAL_SHAPE_TRAINING)}
    cases, _ = validation_cases(args.characters, 1, models.prior)
    cases = [(pool, c, gt_parts(c, real_parts)) for pool, c, *_ in cases] + aposed_cases(args.characters)
    rows = []
    for pool, character, truth in tqdm(cases, desc="characters", unit="character"):
        rows.append({"pool": pool, "character": character.name, **signals(models, character, truth)})
        r = rows[-1]
        tqdm.write(f"{pool:15s} {character.name[:28]:28s} decoder {r['decoder']:5.1f} bones {r['bones']:5.1f} "
                   f"agree {r['agreement']:5.1f}  shape loss {r['shape_fit_loss']:.4f}  "
                   f"chamfer {r['joint_fit_chamfer']:.4f}")
    below = 100 * ROUND4_BELOW  # the share round 4's rule read on the whole mesh, in %
    disagreeing = [r for r in rows if r["agreement"] < below]
    summary = {"characters": len(rows), "disagreeing": len(disagreeing),
               "decoder_failed_among_disagreeing": sum(r["decoder"] < r["bones"] for r in disagreeing)}
    for key in ("shape_fit_loss", "joint_fit_chamfer"):
        for name, group in (("agreeing", [r for r in rows if r["agreement"] >= below]), ("disagreeing", disagreeing)):
            values = [r[key] for r in group]
            summary[f"{key}_{name}"] = {"median": float(np.median(values)) if values else None,
                                        "range": [float(min(values)), float(max(values))] if values else None}
    print(summary)
    print("wrote", record(args.record, {"characters_per_pool": args.characters, "summary": summary, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
