"""Test-time training with a bone term, on the validation pools (#18 item 7: TTT must help on real characters).

On the two real validation characters TTT changed PMD only through its edge term (session 31, by hand: the
driving term alone leaves the heads as they were, its first step already its lowest; the volume term alone
raises the witch's PMD 4.54 -> 7.38, her torso being read as her head): the paper's terms hold the surface
together and keep M near the driving body, and none of them says where the character's own limbs go. The
bone term (:attr:`zpt_lib.ttt.TTTConfig.w_bones`) does: the points that one bone of the fitted skeleton alone
carries (bone heat of at least ``confidence``, :func:`zpt_lib.joint_fit.bone_anchors`) are pulled to where
that bone's rigid motion puts them.

Pools, cases and pairs as ``benchmarks/joint_fit.py`` (the two real validation characters at their rest, posed
by their own rigs; the same two re-posed into A-poses, the rest estimated; game-like, stylized, clothed
validation characters; 8 validation clip frames), every variant posed by ``zpt transfer``'s path with
today's defaults (fitted joints, M's weights) after test-time training; ``field`` is today's TTT, and
``no ttt`` is given for the question of item 7 (does TTT now lower PMD?). The test pools and the real
suite are not read.

The rule, fixed before the run: ``benchmarks/skin_weights.py``'s round 3 (``benchmarks.joint_fit.judged``
with the ELS clause: admissible when on each generated pool the upper end of the paired PMD difference
interval against today's TTT stays below +10% of its PMD, on the real pools PMD is lower on every
character, and on every pool the lower end of the paired ELS difference is above -0.01; the chosen variant
is the admissible one with the lowest mean over the pools' mean PMDs; none admissible: the term stays off).

    python benchmarks/ttt_bones.py [--characters 12] [--frames 8]    # -> benchmarks/results/ttt_bones.json

Round 2 (session 32, written before it ran): the same variants and rule, the anchors now from bone heat with its
two changes of session 32 (``heat_weights``' defaults: closed pieces that hold bones heated by those and the
bones no piece holds, leaves to the surface), which took the game-like pool's anchors from 63.5% to 94.2% right
(``benchmarks/bone_anchors.py``), the reason round 1 found the term costing that pool.
``python benchmarks/ttt_bones.py --record ttt_bones_held``.
Result (``ttt_bones_held.json``, 2-core AMD EPYC, 21 minutes): **none admissible, the term stays off**, but the
game-like pool's cost is gone: weight 1 at 0.8 now -0.08 [-0.12, -0.05] there, lower on 12 of 12 (round 1:
+0.07 [+0.01, +0.12]), stylized -0.08 [-0.14, -0.02], clothed -0.04 [-0.09, +0.00], A-posed real -0.02 [-0.06,
+0.02], the witch 4.83 -> 3.39 as before; mean of the pools 2.824 against today's 3.004 (round 1: 2.859). What
still fails is the adventurer (2.28 -> 2.35, every variant above today's TTT), so the real pool is not lower on
every character, and the real pool's ELS (-0.008 [-0.015, -0.000], past the -0.01 clause). Item 7's question,
today's TTT against none: unchanged (real +0.13 [-0.02, +0.29], A-posed real -0.16 [-0.39, -0.04]).

Session 31 (2-core AMD EPYC, 12 characters a generated pool, 8 frames, 21 minutes): **none admissible, the term
stays off.** Every variant lowers the witch's PMD (4.83 with today's TTT; 4.11, 3.94, 3.90 with weights 0.3, 1, 3
and anchors at 0.95; 3.39 with weight 1 and anchors at 0.8) and none the adventurer's (2.28 -> 2.35-2.40), so
the real pool fails "lower on every character"; the game-like pool's PMD rises (+0.04 to +0.09, intervals above
zero) and the real pool's ELS falls (-0.003 to -0.014). The best mean of the pools is weight 1 at 0.8 (2.859
against 3.004): stylized -0.05 [-0.12, -0.01], clothed -0.04 [-0.09, +0.00], A-posed real -0.02 [-0.05, +0.02],
game-like +0.07 [+0.01, +0.12], real ELS -0.008 [-0.016, -0.000] (past the -0.01 clause). Item 7's question:
today's TTT against none, PMD, real +0.135 [-0.018, +0.287] (the witch 4.54 -> 4.83, ELS 0.76 -> 0.93), A-posed
real -0.163 [-0.389, -0.037], game-like +0.023 [-0.011, +0.057], stylized +0.020 [-0.090, +0.112], clothed
+0.032 [-0.015, +0.071]: TTT keeps the surface (ELS up everywhere) and moves PMD measurably only on the A-posed
real copies. By hand on the six real cases (not recorded): the driving term alone leaves every pair as it was
(its first step is already its lowest objective, so the tuning keeps the untouched heads), the volume term alone
raises the witch to 7.38 (her torso read as her head: pairs across it hold her arms), the edge term alone gives
what TTT gives (4.79).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.joint_fit import judged, print_verdict, summary, validation_cases  # noqa: E402
from benchmarks.skin_weights import ELS_MARGIN  # noqa: E402

#: variant -> (bone term weight, anchor confidence)
VARIANTS = {"bones 0.3": (0.3, 0.95), "bones 1": (1.0, 0.95), "bones 3": (3.0, 0.95), "bones 1 at 0.8": (1.0, 0.8)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--record", default="ttt_bones")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E
    from zpt_lib.joint_fit import bone_anchors, heat_weights
    from zpt_lib.metrics import els, paired_difference, pmd
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    models = load_models()
    parents = models.prior.config.parents
    cases, codes = validation_cases(args.characters, args.frames, models.prior)
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        ready = prepare(E.without_rig(character), models)
        given = ready.pose_codes(codes, models.prior) if given is None else given
        joints = ready.subject.joints[0].numpy()
        heat = heat_weights(character.vertices, character.faces, joints, parents, visible=True)
        anchors = {c: bone_anchors(character.vertices, character.faces, joints, parents, c, weights=heat)
                   for c in sorted({c for _, c in VARIANTS.values()})}
        found = {"no ttt": None, "field": (0.0, None), **VARIANTS}
        row = {"pool": pool, "character": character.name,
               "anchored": {str(c): float((a >= 0).mean()) for c, a in anchors.items()}}
        for name, setting in found.items():
            params, subject = None, ready.subject
            if setting is not None:
                weight, confidence = setting
                if confidence is not None:
                    subject = replace(subject, bone_anchors=anchors[confidence])
                params = fine_tune(models.field, subject, models.driving_body, given,
                                   TTTConfig.for_category("human", w_bones=weight))[0]
            posed = deform_with(models.field, subject, given, params)
            row[name] = {"pmd": pmd(posed, truth), "els": els(posed, truth, character.faces), "joint_error": 0.0}
        row["rig"] = dict(row["field"], note="no rig variant here: today's TTT, for the summary's table")
        rows.append(row)
        tqdm.write(f"{pool:11s} {character.name[:26]:26s} " + "  ".join(
            f"{k} {row[k]['pmd']:.3f}/{row[k]['els']:.4f}" for k in found))
    variants = ["no ttt", *VARIANTS]
    pools = summary(rows, variants)
    verdict = judged(pools, list(VARIANTS), rows, ELS_MARGIN)
    ttt_vs_none = {pool: paired_difference([r["field"]["pmd"] for r in rows if r["pool"] == pool],
                                           [r["no ttt"]["pmd"] for r in rows if r["pool"] == pool]) for pool in pools}
    written = record(args.record, {"frames": args.frames, "characters_per_pool": args.characters,
                                   "torch_threads": torch.get_num_threads(), "variants": VARIANTS,
                                   "els_margin": ELS_MARGIN, "pools": pools, "verdict": verdict,
                                   "todays_ttt_minus_none_pmd": ttt_vs_none, "rows": rows})
    print_verdict(pools, variants, verdict, width=15)
    for pool, d in ttt_vs_none.items():
        print(f"today's TTT - no TTT, PMD, {pool:11s} {d['mean']:+.3f} [{d['interval'][0]:+.3f}, {d['interval'][1]:+.3f}]")
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
