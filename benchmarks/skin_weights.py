"""Where a character's skin weights should come from: the pose field's, or carried over from the body fitted to it.

The pose field predicts each vertex's skin weights from the shape module's point features. On a
real character that can leave a sleeve, a cape or a held weapon on the wrong bone even when the
joints are in place. The joint fit (``zpt_lib.joint_fit``) already covers the mesh with a rigged
body, re-proportioned and posed at the character's rest; its weights can be carried over to the
character, each vertex taking its nearest body vertices' (``zpt_lib.joint_fit.carried_weights``).
Each variant poses the same pairs with the same shipped pose field, its fitted joints (the default)
and no test-time training, so that the weights are all that differs:

* ``field``: the field's weights (today's); ``body``: the carried weights; ``blend a``: the mix
  ``(1 - a) field + a body``;
* ``rig`` (generated pools only): the character's own rig's weights (the best weights can do here).

Pools as ``benchmarks/joint_fit.py``: the two real shape-training characters posed by their own rigs
(rest known) and, since session 26, the same two re-posed into A-poses (``real-rested``, the rest
estimated), 12 game-like, 12 stylized, 12 clothed validation characters, 8 validation clip frames.
The test pools and the real suite are not read.

The rule, fixed before the run (session 25), the one ``benchmarks/joint_fit.py`` applied: a variant is
*admissible* when on each generated pool the upper end of its paired PMD difference interval
(variant - field) stays below +10% of the field's PMD and on the real characters its PMD is lower
on every one; the chosen variant is the admissible one with the lowest mean over the pools' mean
PMDs, over every round run. The carried weights become the default only when a variant is admissible.

Rounds (session 25): round 1 (``skin_weights_round1.json``), a share everywhere: 0.25 and 0.5
admissible, 0.75 and the carried weights alone not (game-like); round 2 (``skin_weights_round2.json``,
``--blends --reaches 0.02 0.04 0.08``), a full share near the body falling off with the distance:
all three admissible, reach 0.08 the lowest mean over the pools of both rounds (2.274, against 2.322
for share 0.5 and 2.428 for the field's weights): chosen (``zpt_lib.joint_fit.CARRIED_WEIGHTS``).

Round 3 (written before it ran, after the test suites had shown the real humanoids' ELS falling with
TTT, 0.943 -> 0.794, while without TTT it had not moved: TTT tunes the field's weights, and where the
carried share is full there is nothing left for it to tune): ``--ttt`` poses every variant after the
shipped test-time training and adds an ELS clause (on every pool, the real one included, the lower
end of the paired ELS difference interval above -0.01). It supersedes rounds 1-2, which ran without
the TTT every pose gets: the chosen variant is the round-3 admissible one with the lowest mean over
the pools, and M's weights alone stay the default when none is admissible.

Round 3 (``skin_weights_round3.json``, ``--blends 0.25 0.5 --reaches 0.02 0.08 --ttt``): only the share
0.25 everywhere is admissible (the others lower ELS on the game-like pool by more than 0.01, reach
0.02 also on the real one), and is chosen: ``zpt_lib.joint_fit.CARRIED_WEIGHTS``, what
``prepare(..., weights="carried")`` uses. Its full evaluation on the test suites (session 26,
``eval_carried_quarter.json``, ``eval_compare_session26.json``) found the real humanoids' ELS lower
(0.943 -> 0.899, -0.052 [-0.109, -0.015]) with PMD no measurably different, so M's weights stay the
default: two real validation characters are too few to foresee the eleven of the test suite.

Would A-posed copies of the two have foreseen it? ``skin_weights_rested.json`` (session 26, ``--characters 0
--blends 0.25 --reaches 0.08 --ttt``: the real pools alone): no. On ``real-rested`` the quarter share's ELS
moved by -0.001 [-0.002, -0.000] and round 2's full share within 0.08 by -0.009 [-0.010, -0.008], where
the test suite's eleven lost 0.052 and 0.158: what the two lack is the eleven's shapes (mechs, helmets,
bulky bodies), not their rests.

Round 4 (session 29, written before it ran): the weights mixed in are not carried from the fitted body
but made on the character's own surface from its fitted joints by bone heat (``--heat``,
``zpt_lib.joint_fit.heat_weights``): smooth over the surface, where the carried ones jump wherever a
vertex's nearest body vertices change, which round 3 and the test suites blamed for the lost ELS. The
variants ``heat`` (alone) and ``heat blend 0.25`` and ``0.5``, every one after TTT, judged by round 3's
rule (its ELS clause included); the chosen is round 3's way, and the field's weights stay the default
when none is admissible. ``--heat --blends 0.25 0.5 --ttt --record skin_weights_round4``.
Result (``skin_weights_round4.json``, 2-core AMD EPYC, 42 characters, 8 frames): ``heat blend 0.25`` is
admissible and chosen (mean over the pools 2.952 against the field's 3.004): the two real characters
-0.25 [-0.48, -0.01] (lower on both; the witch 4.83 -> 4.35), their A-posed copies -0.02 [-0.04,
-0.01] (lower on 4 of 4), clothed -0.02 [-0.04, -0.00], stylized no measurable difference, game-like
+0.05 [+0.02, +0.09] (measurably worse, inside the margin of +0.29); ELS higher everywhere but
game-like (-0.003, inside -0.01). Bone heat alone is not admissible (game-like +0.39 [+0.23, +0.55],
ELS -0.017), nor a half share (lower on one real character of two: the adventurer 2.28 -> 2.30).

Round 5 (session 30, written before it ran): two changes to bone heat, each for a reason round 4 and the test
suites gave. (a) Pinocchio's visibility test (``--visible``, ``heat_weights(..., visible=True)``): each vertex
heated by its nearest bone *that it sees*, for the game-like pool's +0.39 under bone heat alone (held weapons,
mitten hands against the hips). (b) TTT tunes the share too (``--tuned-blends``, ``TTTConfig.share_lr`` 0.05:
one shift of every vertex's share per pose, up to about 0.3 in 6 steps), for the real humanoids' ELS that every
fixed share lowered after TTT on the test suites (TTT tunes M's part of the weights only, so a fixed share is a
part it cannot smooth). Variants, all after TTT and with the visibility test: ``heat`` (alone), ``heat blend
0.25`` (fixed), ``heat blend 0.25 tuned`` and ``heat blend 0.5 tuned``; judged by round 3's rule (its ELS clause
included); the chosen is the admissible one with the lowest mean over the pools' mean PMDs over rounds 3-5, so a
round-5 variant displaces round 4's ``heat blend 0.25`` (2.952) only with a lower mean. Whatever is chosen goes
to the test suites as a gate (session 26's standard) before it becomes a default.
``--heat --visible --blends 0.25 --tuned-blends 0.25 0.5 --ttt --record skin_weights_round5``.
Result (``skin_weights_round5.json``, 2-core AMD EPYC, 42 characters, 8 frames; the field's rows equal round 4's
to the digit): ``heat blend 0.25 tuned`` is admissible and chosen (mean over the pools 2.888, against round 4's
2.952 and the field's 3.004): the two real characters -0.51 [-1.00, -0.01] (lower on both; the witch 4.83 ->
3.83, where the fixed quarter gave 4.35: TTT raises her share), their A-posed copies -0.04 [-0.07, -0.01] (4 of
4), game-like +0.02 [-0.01, +0.05] (no measurable difference, where the fixed quarter was +0.04 [+0.02, +0.07]:
TTT lowers the share there), stylized -0.03 [-0.09, +0.01], clothed -0.01 [-0.04, +0.00]; ELS higher on every
pool but game-like (-0.001 [-0.002, -0.000]). The half share tuned has the lower mean (2.847) but is not
admissible (level with the field on the adventurer, 2.28). The visibility test alone moves little: against
round 4's rows, bone heat alone -0.035 on the game-like pool (+0.35 [+0.21, +0.50] against the field, still
inadmissible), the fixed quarter within 0.01 everywhere.

Round 6 (session 32, written before it ran): round 5's command again, bone heat now with its two changes of
session 32 (``heat_weights``' defaults: a leaf's bone runs to the mesh's surface, and a closed piece that holds
some bones is heated by those alone; ``benchmarks/bone_anchors.py``: the game-like characters' anchors name the
GT part on 94% of their anchored vertices, against 63.5%), for the game-like pool's +0.35 under bone heat alone. The same
variants and rule; the chosen is the admissible one with the lowest mean over the pools' mean PMDs over rounds 3-6,
and it goes to the test suites as a gate before it becomes a default.
``--heat --visible --blends 0.25 --tuned-blends 0.25 0.5 --ttt --record skin_weights_round6``.
Result (``skin_weights_round6.json``, 2-core AMD EPYC, 42 characters, 8 frames, 43 minutes, half of them beside
another job; run with the piece rule's second version, which restricted a closed piece to the bones it holds
alone: the final one also lets in the bones no piece holds, after this run and ``carried_parts.py`` showed the
first one costing the A-posed adventurer, whose torso piece's fitted arm bones run outside it; not re-run):
**none admissible, M's weights stay.** The game-like pool's loss is gone: against M's weights bone heat alone
-0.09 [-0.28, +0.13] (round 5: +0.35), the quarter share tuned -0.15 [-0.23, -0.08] (round 5: +0.02), the half
share tuned -0.19 [-0.30, -0.09], ELS higher. The quarter shares are lower on both real characters (the witch
4.83 -> 3.83 tuned), the half share tuned and bone heat alone on the witch only (3.38, 3.04; the adventurer 2.28
-> 2.28, 2.39); on the A-posed copies the adventurer at 60 degrees goes the other way (3.90 -> 3.96 with the
quarter tuned, 4.00 with the half; round 5: 3.83, 3.81), so no variant is lower on every real character. Means of the pools: the half share tuned 2.810, bone heat alone
2.853, the quarter tuned 2.861 (round 5: 2.888), M's weights 3.004.

    python benchmarks/skin_weights.py [--characters 12] [--frames 8] [--blends 0.25 0.5 0.75] [--reaches 0.08] [--ttt] [--heat]
        [--visible] [--tuned-blends 0.25] [--share-lr 0.05]

Result: ``benchmarks/results/skin_weights.json`` (``--record`` another name).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.joint_fit import MARGIN, judged, print_verdict, summary, validation_cases  # noqa: E402

#: With ``--ttt`` (round 3), a variant must also keep ELS: on every pool (the real one included) the
#: lower end of its paired ELS difference interval above -0.01.
ELS_MARGIN = 0.01


def posed_with_weights(models, subject, codes, carried=None, share=None, ttt: bool = False,
                       share_lr: float = 0.0) -> np.ndarray:
    """The field's pose of ``subject`` with ``carried`` weights (N, J) mixed in by ``share`` (N,)
    (:func:`zpt_lib.ttt.with_carried`), or the field's own without them; with ``ttt``, after
    the shipped test-time training (which tunes the field's share of the weights, not the carried,
    unless ``share_lr`` > 0: then the share too, ``TTTConfig.share_lr``)."""
    from dataclasses import replace

    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    subject = replace(subject, carried_weights=carried, carried_share=share)
    config = TTTConfig.for_category("human", share_lr=share_lr)
    params = fine_tune(models.field, subject, models.driving_body, codes, config)[0] if ttt else None
    return deform_with(models.field, subject, codes, params)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--blends", type=float, nargs="*", default=[0.25, 0.5, 0.75],
                        help="shares of the carried weights, everywhere")
    parser.add_argument("--reaches", type=float, nargs="*", default=[],
                        help="reaches (normalised units) of a full share near the body "
                             "(zpt_lib.joint_fit.carried_share)")
    parser.add_argument("--ttt", action="store_true", help="pose after the shipped test-time training, and judge "
                                                            "ELS too (round 3)")
    parser.add_argument("--heat", action="store_true", help="the weights mixed in are bone heat's on the fitted "
                                                             "joints (zpt_lib.joint_fit.heat_weights) instead of "
                                                             "the fitted body's (round 4)")
    parser.add_argument("--visible", action="store_true", help="with --heat: bone heat with the visibility test "
                                                                "(heat_weights(..., visible=True); round 5)")
    parser.add_argument("--tuned-blends", type=float, nargs="*", default=[],
                        help="with --ttt: shares everywhere that TTT tunes too (TTTConfig.share_lr; round 5)")
    parser.add_argument("--share-lr", type=float, default=None,
                        help="the step size of --tuned-blends' shares (default: TTTConfig's, 0.05)")
    parser.add_argument("--record", default="skin_weights")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E
    from zpt_lib.ttt import TTTConfig

    if args.share_lr is None:  # one default, TTTConfig's: the record keeps the value used
        args.share_lr = TTTConfig().share_lr
    from zpt_lib.joint_fit import carried_share, carried_weights, heat_weights
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import load_models, prepare

    source = "heat" if args.heat else "body"
    if args.tuned_blends and not args.ttt:
        parser.error("--tuned-blends needs --ttt: the share is tuned by test-time training")
    mixes = {**{f"{source} blend {a:g}" if args.heat else f"blend {a:g}": (a, None) for a in args.blends},
             **{f"reach {r:g}": (1.0, r) for r in args.reaches}}
    tuned = {f"{source} blend {a:g} tuned": (a, None) for a in args.tuned_blends}
    mixes.update(tuned)
    variants = [source, *mixes]
    models = load_models()
    cases, codes = validation_cases(args.characters, args.frames, models.prior)
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        ready = prepare(E.without_rig(character), models, weights="field")
        subject, fitted = ready.subject, ready.joint_fit  # its joints the fitted body's
        given = ready.pose_codes(codes, models.prior) if given is None else given
        body, distance = carried_weights(character.vertices, fitted.body_vertices, models.driving_body.skin_weights)
        if args.heat:
            body = heat_weights(character.vertices, character.faces, fitted.joints, models.prior.config.parents,
                                visible=args.visible)
        everywhere = np.ones(len(body), np.float32)
        found = {"field": (None, None), source: (body, everywhere),
                 **{k: (body, carried_share(distance, a, r)) for k, (a, r) in mixes.items()}}
        if not pool.startswith("real"):
            found["rig"] = (character.skin_weights, everywhere)
        row = {"pool": pool, "character": character.name}
        for name, (carried, share) in found.items():
            posed = posed_with_weights(models, subject, given, carried, share, ttt=args.ttt,
                                       share_lr=args.share_lr if name in tuned else 0.0)
            row[name] = {"pmd": pmd(posed, truth), "els": els(posed, truth, character.faces), "joint_error": 0.0}
        if pool.startswith("real"):  # the summary's table wants a rig entry on every pool: the field's, marked
            row["rig"] = dict(row["field"], note="no rig weights on our skeleton: the field's")
        rows.append(row)
        tqdm.write(f"{pool:9s} {character.name[:30]:30s} " + " ".join(f"{k} {v['pmd']:6.2f}" for k, v in row.items()
                                                                       if isinstance(v, dict)))
    pools = summary(rows, variants)
    verdict = judged(pools, variants, rows, ELS_MARGIN if args.ttt else None)  # round 3: the ELS clause too
    written = record(args.record, {"frames": args.frames, "characters_per_pool": args.characters,
                                   "torch_threads": torch.get_num_threads(), "variants": variants, "ttt": args.ttt,
                                   "visible": args.visible, "share_lr": args.share_lr,
                                   "mixes": {k: {"share": a, "reach": r, "tuned": k in tuned} for k, (a, r) in mixes.items()},
                                   "margin": MARGIN, "pools": pools, "verdict": verdict, "rows": rows})
    print_verdict(pools, variants, verdict, width=12)
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
