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
(rest known), 12 game-like, 12 stylized, 12 clothed validation characters, 8 validation clip frames.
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

    python benchmarks/skin_weights.py [--characters 12] [--frames 8] [--blends 0.25 0.5 0.75] [--reaches 0.08]

Result: ``benchmarks/results/skin_weights.json`` (``--record`` another name).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.joint_fit import MARGIN, judged, summary, validation_cases  # noqa: E402


def posed_with_weights(field, subject, codes, carried=None, share=None) -> np.ndarray:
    """The field's pose of ``subject`` (no test-time training) with ``carried`` weights (N, J) mixed
    in by ``share`` (N,) (:func:`zpt_lib.ttt.character_weights`), or the field's own without them."""
    from dataclasses import replace

    from zpt_lib.ttt import deform_with

    return deform_with(field, replace(subject, carried_weights=carried, carried_share=share), codes)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--blends", type=float, nargs="*", default=[0.25, 0.5, 0.75],
                        help="shares of the carried weights, everywhere")
    parser.add_argument("--reaches", type=float, nargs="*", default=[],
                        help="reaches (normalised units) of a full share near the body: zpt_lib.joint_fit.mixed_weights")
    parser.add_argument("--record", default="skin_weights")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E
    from zpt_lib.joint_fit import carried_share, carried_weights, fit_joints
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import load_models, prepare

    mixes = {**{f"blend {a:g}": (a, None) for a in args.blends}, **{f"reach {r:g}": (1.0, r) for r in args.reaches}}
    variants = ["body", *mixes]
    models = load_models()
    cases, codes = validation_cases(args.characters, args.frames, models.prior)
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        field_only = prepare(E.without_rig(character), models, joints="field")
        fitted = fit_joints(character.vertices, character.faces, models.driving_body, models.prior,
                            field_only.rest, field_only.subject.joints[0].numpy())  # what prepare(joints="fit") puts in
        subject = prepare(E.without_rig(character), models, weights="field").subject
        assert np.allclose(subject.joints[0].numpy(), fitted.joints)
        given = field_only.pose_codes(codes, models.prior) if given is None else given
        body, distance = carried_weights(character.vertices, fitted.body_vertices, models.driving_body.skin_weights)
        everywhere = np.ones(len(body), np.float32)
        found = {"field": (None, None), "body": (body, everywhere),
                 **{k: (body, carried_share(distance, a, r)) for k, (a, r) in mixes.items()}}
        if pool != "real":
            found["rig"] = (character.skin_weights, everywhere)
        row = {"pool": pool, "character": character.name}
        for name, (carried, share) in found.items():
            posed = posed_with_weights(models.field, subject, given, carried, share)
            row[name] = {"pmd": pmd(posed, truth), "els": els(posed, truth, character.faces), "joint_error": 0.0}
        if pool == "real":  # the summary's table wants a rig entry on every pool: the field's, marked
            row["rig"] = dict(row["field"], note="no rig weights on our skeleton: the field's")
        rows.append(row)
        tqdm.write(f"{pool:9s} {character.name[:30]:30s} " + " ".join(f"{k} {v['pmd']:6.2f}" for k, v in row.items()
                                                                       if isinstance(v, dict)))
    pools = summary(rows, variants)
    verdict = judged(pools, variants)
    written = record(args.record, {"frames": args.frames, "characters_per_pool": args.characters,
                                   "torch_threads": torch.get_num_threads(), "variants": variants,
                                   "mixes": {k: {"share": a, "reach": r} for k, (a, r) in mixes.items()},
                                   "margin": MARGIN, "pools": pools, "verdict": verdict, "rows": rows})
    print(f"\n{'pool':9s} {'variant':12s} {'PMD':>6s} {'ELS':>6s}  vs field")
    for pool, entry in pools.items():
        for v in ["field", *variants, "rig"]:
            m, d = entry[v], entry[v].get("vs_field")
            text = (f"{d['mean']:+.2f} [{d['interval'][0]:+.2f}, {d['interval'][1]:+.2f}], lower on "
                    f"{m['lower_on']}/{entry['characters']}") if d else ""
            print(f"{pool:9s} {v:12s} {m['pmd']:6.2f} {m['els']:6.3f}  {text}")
    for v, r in verdict["variants"].items():
        print(f"{v:12s} admissible {r['admissible']}, mean of the pools {r['mean_of_pools']:.3f}")
    print(f"field: mean of the pools {verdict['field_mean_of_pools']:.3f}; chosen: {verdict['chosen']}")
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
