"""A candidate pose field against the shipped one, the whole method, on the validation pools.

A candidate is a folder with ``pose_human.pt`` and ``driving_body_human.npz`` from ``zpt train pose``
(``shape_human.pt`` too when it was trained on another shape decoder; else the shipped decoder is
used). Both pose the same pairs as ``prepare`` and ``transfer`` do: shape fit, rest estimate, fitted
joints, M's weights, the shipped test-time training. Pools as ``benchmarks/joint_fit.py``: the two real
shape-training characters posed by their own rigs (rest known) and re-posed into A-poses
(``real-rested``, the rest estimated), 12 game-like, 12 stylized, 12 clothed validation characters, 8
validation clip frames. The test pools and the real suite are not read.

The rule, fixed before the first run (session 27), ``benchmarks/skin_weights.py``'s round 3: the
candidate is admissible when on each generated pool the upper end of its paired PMD difference
interval stays below +10% of the shipped PMD, on the real pools its PMD is lower on every character,
and on every pool the lower end of its paired ELS difference interval is above -0.01; only then is it
worth a full evaluation.

First candidate (session 27): the shipped field fine-tuned 1,500 steps on codes fitted to each
training body as to a new character (``zpt train pose --profile full --data data/full --start-from
checkpoints/pose_human.pt --fitted-codes --steps 1500 --out out/experiments/fitted_codes/pose_human.pt``;
log ``checkpoints/logs/experiment_fitted_codes_pose.log``): M is trained on learnt codes and handed fitted
ones, which the decoder reads differently.

    python benchmarks/candidate_field.py --candidate out/experiments/fitted_codes [--characters 12] [--frames 8]
    python benchmarks/candidate_field.py --rest unpose --record candidate_unposed

Second candidate (session 28, ``--rest unpose``): the shipped models, with the character's estimated rest undone
on the mesh (``prepare(rest="unpose")``: the mesh taken back to a T-pose by the body fitted to it,
:func:`zpt_lib.joint_fit.unposed`; the shape code, parts, M's features and the carried-back joints read there; the
pose absolute) against today's default (the rest estimated and the pose taken relative to it). A rest reading is
what is compared, so on every pool both are handed the absolute codes and read the rest themselves, as on the real
suite (the ``real`` pool's rest-known codes are not used); the same rule as above, fixed before the run.
Round 1 (``candidate_unposed.json``: one round, the fitted joints carried back): not admissible. The game-like pool
is measurably better (-0.09 [-0.19, -0.01]), stylized and clothed no measurably different, but on the A-posed real
pool the witch is worse at both rests (7.79 -> 8.29, 5.98 -> 6.54; the adventurer 2.73 -> 2.30, 3.90 -> 3.14) and its
ELS interval reaches -0.013. By hand on those four (``--rest unpose`` then the un-posed mesh prepared again): its rest
read again on the un-posed witch is still 17-21 degrees down, and the joints fitted again there pose her better.
Round 2 (``--round 2``, ``candidate_unposed_round2.json``), two variants written before the run (``zpt_lib.pipeline.UNPOSE``):
``unpose_refit`` (one round, the joints fitted again on the un-posed mesh) and ``unpose_twice`` (two rounds, the
second undoing the rest read on the first's mesh, then refitted). The rule as above, but with ties read as what they
are: the T-posed ``real`` pool is passed when no character is higher by more than 0.01 (a T-posed character read as
one is not changed, so "lower on every character" cannot hold there); the A-posed ``real-rested`` pool must be lower
on every character. The admissible variant lowest on the mean of the pools is chosen.
Round 2's result: neither is admissible. ``unpose_refit`` is measurably better on the A-posed real pool (5.10 ->
4.14, -0.96 [-1.68, -0.13]) but lower on 3 of its 4 (the witch at 60 degrees 5.98 -> 6.27) and its ELS interval
there reaches -0.010; no measurable difference on the generated pools. ``unpose_twice`` is worse (a game-like
character 6.03 -> 12.65). Read on the real suite for the report (``zpt eval --rest unpose --suites real``,
``eval_unposed_real.json``: ours 15.15 -> 20.71, +5.16 [+1.33, +9.53], ELS 0.943 -> 0.688) and on its pictures
(``benchmarks/unposing.py``): un-posing tears the meshes whose arms hang against the body (2-11% of their edges).
Round 3 (``--round 3``, ``candidate_unposed_round3.json``), one variant written before the run: ``unpose_inpainted``,
round 2's ``unpose_refit`` un-posing by weights matched by normals and inpainted
(:func:`zpt_lib.joint_fit.inpainted_weights`, Abdrashitov et al. 2023's thresholds, not tuned), so that a torso
vertex against a hanging arm is not moved with the arm. Round 2's rule. Result: not admissible (the A-posed real
pool -0.53 [-1.48, +0.05], lower on 3 of 4, the witch at 60 degrees 5.98 -> 6.14; the game-like pool +0.19 [-0.01,
+0.57], one character 6.03 -> 8.31, past the 10% margin, its ELS interval reaching -0.014). The default stays.

Result: ``benchmarks/results/candidate_field.json`` (``--record`` another name). The first candidate (2-core AMD EPYC;
held-out PMD after its fine-tune 1.52, the shipped field's 1.50) is no measurably different on any pool: real +0.07
[-0.18, +0.32] (lower on 1 of 2), A-posed real +0.03 [-0.09, +0.16], game-like +0.01 [-0.03, +0.05], stylized +0.05
[-0.04, +0.17], clothed +0.04 [-0.02, +0.11]; its ELS is a little higher (+0.001 to +0.002, the intervals above zero
on four pools). Not admissible; the shipped field stays. The checkpoint is not kept.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._record import record  # noqa: E402
from benchmarks.joint_fit import MARGIN, judged, print_verdict, summary, validation_cases  # noqa: E402
from benchmarks.skin_weights import ELS_MARGIN  # noqa: E402


#: round 2's variants: prepare's ``unpose`` settings
ROUND_1 = {"rounds": 1, "joints": "carried", "weights": "carried"}  # --rest unpose's first round
ROUND_2 = {"unpose_refit": {"rounds": 1, "joints": "refit", "weights": "carried"},
           "unpose_twice": {"rounds": 2, "joints": "refit", "weights": "carried"}}
ROUND_3 = {"unpose_inpainted": {"rounds": 1, "joints": "refit", "weights": "inpainted"}}
#: round 2: on the T-posed real pool a variant may be this much higher on a character (a tie)
TIE = 0.01


def posed(models, character, codes, given, rest: str = "estimate", unpose=None):
    """``character`` posed as ``prepare(..., rest=rest)`` and ``transfer`` pose it with ``models``: by
    ``given`` codes (already relative to its rest) or, when None, by the absolute ``codes`` (taken from
    its estimated rest, or from the T-pose it was un-posed to)."""
    from zpt_lib import evaluate as E
    from zpt_lib.pipeline import prepare
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    ready = prepare(E.without_rig(character), models, rest=rest, unpose=unpose)
    codes = ready.pose_codes(codes, models.prior) if given is None else given
    params = fine_tune(models.field, ready.subject, models.driving_body, codes, TTTConfig.for_category("human"))[0]
    return deform_with(models.field, ready.subject, codes, params)


def with_ties_on_the_t_posed_pool(verdict: dict, pools: dict, names: list, rows: list) -> dict:
    """Round 2's rule: :func:`judged`'s, with the T-posed ``real`` pool passed when no character is
    higher than the shipped by more than :data:`TIE`; the choice made again among those admissible."""
    without = judged({p: e for p, e in pools.items() if p != "real"}, names)  # every clause but the real pool's
    for v in names:
        ties = all(r[v]["pmd"] <= r["field"]["pmd"] + TIE for r in rows if r["pool"] == "real")
        verdict["variants"][v]["admissible"] = bool(without["variants"][v]["admissible"] and ties
                                                    and verdict["els"][v]["ok"])
        verdict["variants"][v]["t_posed_real_ties"] = bool(ties)
    admissible = [v for v in names if verdict["variants"][v]["admissible"]]
    verdict["chosen"] = min(admissible, key=lambda v: verdict["variants"][v]["mean_of_pools"]) if admissible else "field"
    verdict["rule"] = f"round 2: the T-posed real pool passed when no character is higher by more than {TIE}"
    return verdict


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--candidate", help="folder with pose_human.pt and driving_body_human.npz (default: the "
                                            "shipped models, for a --rest candidate)")
    parser.add_argument("--rest", choices=["estimate", "unpose"], default="estimate",
                        help="how the candidate reads the rest (prepare's rest=); with unpose both are handed "
                             "absolute codes on every pool")
    parser.add_argument("--round", type=int, choices=[1, 2, 3], default=1,
                        help="with --rest unpose: round 1 (the carried joints), round 2 or 3 (ROUND_2's, ROUND_3's "
                             "variants)")
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--record", default="candidate_field")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS, load_models

    shipped = load_models()
    candidate = shipped
    if args.candidate:
        own_shape = Path(args.candidate) / "shape_human.pt"
        candidate = load_models(args.candidate, shape=own_shape if own_shape.is_file() else
                                Path(DEFAULT_CHECKPOINTS) / "shape_human.pt")
    elif args.rest == "estimate":
        parser.error("give a --candidate folder, or a --rest other than the default's")
    cases, codes = validation_cases(args.characters, args.frames, shipped.prior)
    variants = {"candidate": (candidate, args.rest, ROUND_1 if args.rest == "unpose" else None)}
    if args.round > 1:
        if args.rest != "unpose":
            parser.error("--round 2 and 3 are rounds of --rest unpose")
        rounds = ROUND_2 if args.round == 2 else ROUND_3
        variants = {name: (shipped, "unpose", settings) for name, settings in rounds.items()}
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        row = {"pool": pool, "character": character.name}
        if args.rest != "estimate":
            given = None  # a rest reading is compared: both read the rest themselves
        for name, (models, rest, unpose) in {"field": (shipped, "estimate", None), **variants}.items():
            out = posed(models, character, codes, given, rest, unpose)
            row[name] = {"pmd": pmd(out, truth), "els": els(out, truth, character.faces), "joint_error": 0.0}
        row["rig"] = dict(row["field"], note="no rig variant here: the shipped field's, for the summary's table")
        rows.append(row)
        tqdm.write(f"{pool:11s} {character.name[:30]:30s} shipped {row['field']['pmd']:6.2f}  "
                   + "  ".join(f"{name} {row[name]['pmd']:6.2f}" for name in variants))
    names = list(variants)
    pools = summary(rows, names)
    verdict = judged(pools, names, rows, ELS_MARGIN)
    if args.round > 1:
        verdict = with_ties_on_the_t_posed_pool(verdict, pools, names, rows)
    written = record(args.record, {"candidate": str(args.candidate or "the shipped models"), "rest": args.rest,
                                   "round": args.round, "variants": {n: v[2] for n, v in variants.items()},
                                   "frames": args.frames,
                                   "characters_per_pool": args.characters, "torch_threads": torch.get_num_threads(),
                                   "margin": MARGIN, "els_margin": ELS_MARGIN, "pools": pools, "verdict": verdict,
                                   "rows": rows})
    print_verdict(pools, names, verdict, width=max(10, *map(len, names)))
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
